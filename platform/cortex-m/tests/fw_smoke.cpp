// fw_smoke: the firmware harness works end to end: semihosting console, C++ static
// construction, no heap use during startup, the FPU, and instruction counting.
#include <cmath>
#include <cstdint>

#include "ccge_fw/instr_count.h"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

namespace {

int failures = 0;

void check(bool ok, const char* what) {
  ccge_fw_write(ok ? "  ok   " : "  FAIL ");
  ccge_fw_write(what);
  ccge_fw_write("\n");
  if (!ok) ++failures;
}

volatile std::uint32_t& reg(std::uintptr_t addr) {
  return *reinterpret_cast<volatile std::uint32_t*>(addr);
}

// A constructor that must have run before main() (via .init_array). With
// -fno-use-cxa-atexit GCC puts a global's destructor in .fini_array, but a function-local
// static's destructor is registered with atexit() at first use: that must not need the
// heap. (Destructors never run: firmware exits through semihosting when main returns.)
volatile std::uint32_t destroyed = 0u;
struct InitProbe {
  std::uint32_t value;
  InitProbe() : value(0xC0FFEEu) {}
  ~InitProbe() { destroyed = value; }
};
InitProbe init_probe;

// In .data: only right if Reset_Handler copied the initial values from flash.
volatile std::uint32_t data_probe = 0x5EED1234u;

InitProbe& local_probe() {
  static InitProbe probe;
  return probe;
}

// Exactly 2 * n instructions (n >= 1): n x (subs, bne).
inline void known_loop(std::uint32_t n) {
  __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
}

std::uint32_t diff(std::uint32_t a, std::uint32_t b) { return a > b ? a - b : b - a; }

}  // namespace

int main() {
  // Read before anything else can allocate.
  const std::uint32_t heap_requests_at_main = ccge_fw_heap_requests();

  ccge_fw_write("fw_smoke: hello from CPUID ");
  ccge_fw_write_hex32(reg(0xE000ED00u));
  ccge_fw_write("\n");

  check(heap_requests_at_main == 0u, "startup made no heap request (_sbrk not called)");
  check(data_probe == 0x5EED1234u, ".data initialised from flash");
  check(init_probe.value == 0xC0FFEEu, "static constructor ran before main");
  check(local_probe().value == 0xC0FFEEu && ccge_fw_heap_requests() == 0u,
        "function-local static (atexit registration) needs no heap");

  // FPU: CP10/CP11 enabled by Reset_Handler; any FP instruction would UsageFault otherwise.
  check(((reg(0xE000ED88u) >> 20) & 0xFu) == 0xFu, "CPACR grants CP10/CP11 (FPU on)");
  volatile float two = 2.0f;
  const float root = std::sqrt(two);
  float basel = 0.0f;  // sum 1/k^2, k = 1..1000 = pi^2/6 - ~1/1000
  for (int k = 1000; k >= 1; --k) basel += 1.0f / (static_cast<float>(k) * static_cast<float>(k));
  ccge_fw_write("  sqrt(2) = ");
  ccge_fw_write_f32(root, 6);
  ccge_fw_write(", sum 1/k^2 (k<=1000) = ");
  ccge_fw_write_f32(basel, 6);
  ccge_fw_write("\n");
  check(std::fabs(root * root - 2.0f) < 1e-6f, "float sqrt");
  check(std::fabs(basel - 1.6439345f) < 1e-5f, "float series");

  // Instruction counting.
  ccge_fw_count_start();
  const std::uint32_t empty = ccge_fw_count_stop();
  ccge_fw_write("  empty measurement: ");
  ccge_fw_write_u32(empty);
  ccge_fw_write(" instructions (overhead removed: ");
  ccge_fw_write_u32(ccge_fw_count_overhead());
  ccge_fw_write(")\n");
  check(empty <= 3u, "empty measurement ~ 0");

  constexpr std::uint32_t n = 1000u;
  ccge_fw_count_start();
  known_loop(n);
  const std::uint32_t counted = ccge_fw_count_stop();
  ccge_fw_write("  known loop of 2*1000 instructions: counted ");
  ccge_fw_write_u32(counted);
  ccge_fw_write("\n");
  check(diff(counted, 2u * n) <= 3u, "loop count within a few instructions of 2n");

  // Instructions per SysTick tick, measured directly on the counter (the library assumes
  // CCGE_FW_INSTR_PER_TICK = 40): 2e6 instructions should be 50000 ticks.
  constexpr std::uint32_t big = 1000000u;
  const std::uint32_t t0 = reg(0xE000E018u);
  known_loop(big);
  const std::uint32_t t1 = reg(0xE000E018u);
  const std::uint32_t ticks = (t0 - t1) & 0xFFFFFFu;  // down-counter, period 2^24
  ccge_fw_write("  2000000 instructions = ");
  ccge_fw_write_u32(ticks);
  ccge_fw_write(" SysTick ticks -> ");
  ccge_fw_write_f32(2.0f * static_cast<float>(big) / static_cast<float>(ticks), 3);
  ccge_fw_write(" instructions/tick\n");
  check(diff(ticks * CCGE_FW_INSTR_PER_TICK, 2u * big) <= 2u * CCGE_FW_INSTR_PER_TICK,
        "SysTick tick = CCGE_FW_INSTR_PER_TICK instructions");

  ccge_fw_write(failures == 0 ? "fw_smoke: PASS\n" : "fw_smoke: FAILED\n");
  return failures == 0 ? 0 : 1;
}
