// Fuzz target for the guard's file (ccge/rl/guard_file.hpp: guard.bin), on the small learner's
// shape: RolloutPolicy<float, 3, 1, 16, 2>.
//
// Contracts checked, for the input as it is and with both checksums recomputed:
//   - check_guard_file and load_guard_file agree on every input;
//   - a refused file leaves the policy (every parameter and offset) as it was;
//   - a file that loads re-saves (with the header fields it returned) to exactly its bytes,
//     its checksums are right (independent CRC-32), its task tag is not the reserved
//     kAnyGuardTask, and its task check is exact: asked for the stored tag it loads, asked
//     for another it is refused with TaskMismatch.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "ccge/rl/guard_file.hpp"
#include "ccge/rl/rollout_policy.hpp"
#include "fuzz_common.hpp"
#include "fuzz_sizes.hpp"

namespace {

using namespace ccge;
using Policy = fuzz::SmallPolicy;
using rl::GuardFileError;
constexpr const char* kName = "fuzz_guard_file";

std::vector<float> flat(const Policy& p) {
  std::vector<float> v(Policy::kParams);
  p.export_parameters(v.data());
  return v;
}

struct Fixture {
  Policy policy;
  std::vector<float> baseline;

  Fixture() {
    Rng rng(21);
    policy.actor().init(rng);
    for (int c = 0; c < Policy::kCritics; ++c) {
      policy.critic(c).init(rng);
      policy.set_offset(c, 100.0f * rng.uniform());
    }
    baseline = flat(policy);
  }

  void check(const std::uint8_t* in, std::size_t size) {
    rl::GuardFileInfo checked, loaded;
    const GuardFileError c = rl::check_guard_file<Policy>(in, size, &checked);
    const GuardFileError e = rl::load_guard_file(policy, in, size, &loaded);
    if (c != e) fuzz::fail(kName, "check_guard_file and load_guard_file disagree");
    if (e != GuardFileError::Ok) {
      if (std::memcmp(flat(policy).data(), baseline.data(), sizeof(float) * baseline.size()) != 0)
        fuzz::fail(kName, "a refused file changed the policy");
      return;
    }
    if (checked.task != loaded.task || checked.uncertainty != loaded.uncertainty ||
        std::memcmp(&checked.training_lambda, &loaded.training_lambda, 4) != 0 ||
        std::memcmp(&checked.training_q_epsilon, &loaded.training_q_epsilon, 4) != 0)
      fuzz::fail(kName, "check_guard_file and load_guard_file return other header fields");
    std::vector<std::uint8_t> again(rl::guard_file_size<Policy>());
    if (rl::save_guard_file(policy, loaded, again.data(), again.size()) != again.size())
      fuzz::fail(kName, "a loaded guard does not save");
    if (!fuzz::same_bytes(again, in, size))
      fuzz::fail(kName, "a loaded file does not re-save to the same bytes");
    constexpr std::size_t h = rl::kGuardHeaderBytes;
    if (fuzz::bitwise_crc32(in, h - 4) != fuzz::get_u32(in + h - 4) ||
        fuzz::bitwise_crc32(in + h, size - h) != fuzz::get_u32(in + h - 8))
      fuzz::fail(kName, "a file with a wrong checksum loaded");
    if (loaded.task == rl::kAnyGuardTask)
      fuzz::fail(kName, "a file with the reserved task tag loaded");
    std::uint32_t other = loaded.task ^ 1u;  // another tag, never the wildcard
    if (other == rl::kAnyGuardTask) other ^= 2u;
    if (rl::check_guard_file<Policy>(in, size, nullptr, loaded.task) != GuardFileError::Ok ||
        rl::check_guard_file<Policy>(in, size, nullptr, other) != GuardFileError::TaskMismatch)
      fuzz::fail(kName, "the task check is not exact");
    policy.import_parameters(baseline.data());
  }
};

void repair(std::vector<std::uint8_t>& b) {
  constexpr std::size_t h = rl::kGuardHeaderBytes;
  if (b.size() < h) return;
  fuzz::put_u32(b.data() + h - 8, fuzz::bitwise_crc32(b.data() + h, b.size() - h));
  fuzz::put_u32(b.data() + h - 4, fuzz::bitwise_crc32(b.data(), h - 4));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Fixture* f = new Fixture();
  f->check(data, size);
  std::vector<std::uint8_t> repaired = fuzz::bytes_of(data, size);
  repair(repaired);
  f->check(repaired.data(), repaired.size());
  return 0;
}
