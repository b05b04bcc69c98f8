// Firmware side of the golden test: runs the golden case on the emulated Cortex-M and compares
// every value with the host's (golden_values.hpp, generated at build time by gen_golden.cpp
// from the same source). RNG sections must match bit for bit; the others within a relative
// tolerance of 1e-4 (host and target differ in FMA contraction and summation order).
// Exit status 0 = all match, 1 = a mismatch, 2 = the core used the heap.
#include <cmath>
#include <cstring>

#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"
#include "golden_values.hpp"
#include "mlp_golden_case.hpp"

namespace {

ccge::golden::Case g_case;  // static storage: the case is ~100 KB

constexpr float kRelativeTolerance = 1e-4f;

struct Checker {
  int index = 0;
  int mismatches[ccge::golden::kSectionCount] = {};
  float worst[ccge::golden::kSectionCount] = {};
  float section_max_abs[ccge::golden::kSectionCount] = {};

  // Per-section magnitude, so that values that are zero up to rounding are judged against
  // the section's scale (1e-4 of its largest value) rather than their own.
  void prepare() {
    int start = 0;
    for (int s = 0; s < ccge::golden::kSectionCount; ++s) {
      for (int i = start; i < ccge::golden::kGoldenSectionEnd[s]; ++i) {
        float v;
        std::memcpy(&v, &ccge::golden::kGoldenBits[i], sizeof v);
        if (std::isfinite(v) && std::fabs(v) > section_max_abs[s])
          section_max_abs[s] = std::fabs(v);
      }
      start = ccge::golden::kGoldenSectionEnd[s];
    }
  }

  void operator()(std::uint8_t section, float value) {
    if (index >= ccge::golden::kGoldenCount) {
      ++mismatches[section];
      return;
    }
    const std::uint32_t want_bits = ccge::golden::kGoldenBits[index++];
    std::uint32_t got_bits;
    std::memcpy(&got_bits, &value, sizeof got_bits);
    if (ccge::golden::section_is_exact(section)) {
      if (got_bits != want_bits) ++mismatches[section];
      return;
    }
    float want;
    std::memcpy(&want, &want_bits, sizeof want);
    const float scale = std::fmax(std::fabs(want), 1e-3f * section_max_abs[section]);
    const float err = std::fabs(value - want) / (scale > 0.0f ? scale : 1.0f);
    if (!(err <= kRelativeTolerance)) ++mismatches[section];
    if (err > worst[section] || err != err) worst[section] = err;
  }
};

Checker g_checker;

}  // namespace

int main() {
  g_checker.prepare();
  const std::uint32_t heap_before = ccge_fw_heap_requests();
  ccge::golden::run_case(g_case, g_checker);
  const bool heap_used = ccge_fw_heap_requests() != heap_before;

  int total = 0;
  for (int s = 0; s < ccge::golden::kSectionCount; ++s) {
    ccge_fw_write(ccge::golden::kSectionNames[s]);
    ccge_fw_write(": mismatches ");
    ccge_fw_write_i32(g_checker.mismatches[s]);
    ccge_fw_write(", worst relative error x1e6 ");
    ccge_fw_write_f32(g_checker.worst[s] * 1e6f, 3);
    ccge_fw_write("\n");
    total += g_checker.mismatches[s];
  }
  if (g_checker.index != ccge::golden::kGoldenCount) {
    ccge_fw_write("value count differs from the host's\n");
    total += 1;
  }
  ccge_fw_write(total == 0 ? "golden: PASS\n" : "golden: FAIL\n");
  if (heap_used) {
    ccge_fw_write("core used the heap\n");
    return 2;
  }
  return total == 0 ? 0 : 1;
}
