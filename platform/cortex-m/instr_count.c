#include "ccge_fw/instr_count.h"

#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
#define CSR_ENABLE 1u
#define CSR_TICKINT 2u
#define CSR_CLKSOURCE 4u /* processor clock (25 MHz on mps2), not the 1 MHz reference */
#define SCB_ICSR (*(volatile uint32_t*)0xE000ED04u)
#define ICSR_PENDSTCLR (1u << 25)

/* start/stop are never inlined (not even into configure() or under LTO), so that the
 * calibrated overhead is the cost of the very call sequence every caller uses. */
#define NOINLINE __attribute__((noinline))

/* Keeps GCC from moving memory accesses of the measured code across the counter reads. */
#define COMPILER_BARRIER() __asm__ volatile("" ::: "memory")

/* Instructions per iteration of the spin loop in spin_to_edge(). */
#define SPIN_LOOP_INSTR 4u

void SysTick_Handler(void);

static volatile uint32_t wraps;
static uint32_t reload = 0xFFFFFFu;
static int configured;
static uint32_t overhead;

void SysTick_Handler(void) { wraps = wraps + 1u; }

/* Monotonic tick index from a counter value v and the wrap count w read after it.
 * SysTick counts reload..1, 0, reload..; the interrupt (wraps++) comes on the step to 0,
 * so v == 0 is the last tick of the period that w already counts. */
static uint64_t tick_index(uint32_t w, uint32_t v) {
  const uint64_t period = (uint64_t)reload + 1u;
  return (uint64_t)w * period + (v == 0u ? 0u : period - v);
}

/* Busy-waits for the next tick edge, counting the SPIN_LOOP_INSTR-long iterations: they
 * measure how far the caller was from the edge, i.e. the sub-tick part of the count. */
static inline uint32_t spin_to_edge(uint32_t* v_after) {
  uint32_t v0, v, k;
  __asm__ volatile(
      "ldr  %0, [%3]\n"
      "movs %2, #0\n"
      "1:\n"
      "ldr  %1, [%3]\n"
      "adds %2, %2, #1\n"
      "cmp  %1, %0\n"
      "beq  1b\n"
      : "=&r"(v0), "=&r"(v), "=&r"(k)
      : "r"(&SYST_CVR)
      : "cc", "memory");
  *v_after = v;
  return k;
}

/* 1 + 2n instructions (n >= 1), n left intact so the compiler adds no copy. */
static inline void calibration_loop(uint32_t n) {
  uint32_t tmp;
  __asm__ volatile(
      "mov  %0, %1\n"
      "1:\n"
      "subs %0, %0, #1\n"
      "bne  1b\n"
      : "=&r"(tmp)
      : "r"(n)
      : "cc");
}

static void configure(void) {
  SYST_CSR = 0u;
  SYST_RVR = reload;
  SYST_CVR = 0u; /* any write clears the counter; it reloads on the next tick */
  wraps = 0u;
  SYST_CSR = CSR_CLKSOURCE | CSR_TICKINT | CSR_ENABLE;
  configured = 1;
  /* Calibrate on the path a user measurement takes. One empty start/stop would carry its
   * own rounding by the 4-instruction spin into every result, so average the excess over
   * loops of 2n + 1 instructions, whose lengths cover all spin phases. Deterministic under
   * -icount: no need to repeat. */
  enum { CALIBRATION_RUNS = 20 };
  overhead = 0u;
  int32_t excess = 0;
  for (uint32_t n = 1u; n <= CALIBRATION_RUNS; ++n) {
    ccge_fw_count_start();
    calibration_loop(n);
    excess += (int32_t)ccge_fw_count_stop() - (int32_t)(2u * n + 1u);
  }
  overhead = excess > 0 ? ((uint32_t)excess + CALIBRATION_RUNS / 2u) / CALIBRATION_RUNS : 0u;
}

NOINLINE void ccge_fw_count_start(void) {
  if (!configured) configure();
  COMPILER_BARRIER();
  /* Restarting the counter puts a tick boundary a fixed number of instructions before the
   * measured code (QEMU restarts the tick period on the write), so only stop() needs the
   * sub-tick correction. A SysTick interrupt that was already pending is dropped with it. */
  SYST_CVR = 0u;
  SCB_ICSR = ICSR_PENDSTCLR;
  wraps = 0u;
  COMPILER_BARRIER();
}

static inline uint64_t stop_common(void) {
  COMPILER_BARRIER();
  uint32_t v;
  const uint32_t k = spin_to_edge(&v);
  const uint32_t w = wraps;
  COMPILER_BARRIER();
  /* Ticks since start() are exact; the spin up to the last edge is not measured code.
   * tick_index() is 0 at the counter restart in start(). */
  const uint64_t instr = tick_index(w, v) * CCGE_FW_INSTR_PER_TICK - (uint64_t)k * SPIN_LOOP_INSTR;
  return instr > overhead ? instr - overhead : 0u;
}

NOINLINE uint32_t ccge_fw_count_stop(void) {
  const uint64_t n = stop_common();
  return n > UINT32_MAX ? UINT32_MAX : (uint32_t)n;
}

NOINLINE uint64_t ccge_fw_count_stop64(void) { return stop_common(); }

uint32_t ccge_fw_count_overhead(void) { return overhead; }

void ccge_fw_count_set_reload(uint32_t new_reload) {
  new_reload &= 0xFFFFFFu;
  reload = new_reload == 0u ? 1u : new_reload;
  configure();
}
