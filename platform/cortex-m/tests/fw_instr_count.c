/* fw_instr_count: accuracy of ccge_fw_count_* against loops of known length, and the wrap
 * handling (the 24-bit SysTick is made to wrap often with a small reload).
 *
 * With a small reload the SysTick interrupt itself adds a few instructions per wrap (5 at
 * -O2), which are really executed and so correctly counted; the tolerances allow up to
 * ISR_SLACK per wrap. A lost or doubled wrap would be off by a whole period (>= 400). */
#include <stdint.h>

#include "ccge_fw/instr_count.h"
#include "ccge_fw/semihosting.h"

#define ISR_SLACK 16u
#define BASE_SLACK 4u /* loop-counter copy (1) + sub-tick quantisation (+-1) + margin */

static int failures;

/* Exactly 2 * n instructions (n >= 1). */
static inline void known_loop(uint32_t n) {
  __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
}

static uint32_t measure(uint32_t n) {
  ccge_fw_count_start();
  known_loop(n);
  return ccge_fw_count_stop();
}

/* Allowed excess over 2n instructions with SysTick period (reload + 1) ticks. */
static int32_t slack(uint32_t n, uint32_t reload) {
  const uint32_t wraps = (2u * n) / (CCGE_FW_INSTR_PER_TICK * (reload + 1u)) + 1u;
  return (int32_t)(BASE_SLACK + (reload == 0xFFFFFFu ? 0u : ISR_SLACK * wraps));
}

static void report(const char* label, int32_t lo, int32_t hi, int32_t max_hi) {
  ccge_fw_write(label);
  ccge_fw_write(": count - 2n in [");
  ccge_fw_write_i32(lo);
  ccge_fw_write(", ");
  ccge_fw_write_i32(hi);
  ccge_fw_write("]");
  if (lo < -(int32_t)BASE_SLACK || hi > max_hi) {
    ccge_fw_write("  FAIL: allowed [-");
    ccge_fw_write_u32(BASE_SLACK);
    ccge_fw_write(", ");
    ccge_fw_write_i32(max_hi);
    ccge_fw_write("]");
    ++failures;
  }
  ccge_fw_write("\n");
}

static void run(uint32_t reload) {
  if (reload != 0xFFFFFFu) ccge_fw_count_set_reload(reload);
  ccge_fw_write("reload ");
  ccge_fw_write_hex32(reload);
  ccge_fw_write(" (overhead ");
  ccge_fw_write_u32(ccge_fw_count_overhead());
  ccge_fw_write(")\n");

  const uint32_t max_n = 200u; /* 2..400 instructions: every sub-tick phase, several times */
  int32_t lo = INT32_MAX, hi = INT32_MIN;
  for (uint32_t n = 1u; n <= max_n; ++n) {
    const int32_t err = (int32_t)measure(n) - (int32_t)(2u * n);
    if (err < lo) lo = err;
    if (err > hi) hi = err;
  }
  report("  n = 1..200", lo, hi, slack(max_n, reload));

  const uint32_t big = 1000000u;
  const int32_t err = (int32_t)measure(big) - (int32_t)(2u * big);
  report("  n = 1000000", err, err, slack(big, reload));
}

int main(void) {
  ccge_fw_count_start(); /* first use: configure + calibrate */
  (void)ccge_fw_count_stop();
  run(0xFFFFFFu);
  run(99u); /* wrap every 4000 instructions */
  run(9u);  /* wrap every 400 instructions */
  return failures == 0 ? 0 : 1;
}
