/* Emulated-instruction counting on QEMU (-icount shift=0) with SysTick.
 *
 * QEMU 7.2 does not emulate the DWT cycle counter. Under -icount shift=0 every guest
 * instruction advances virtual time by exactly 1 ns and the mps2 SysTick (processor clock
 * source) runs at 25 MHz, so one SysTick tick is 40 instructions (measured: 2 000 000
 * instructions = 50 000 ticks on both an500 and an386). To get below that granularity,
 * start() restarts the counter (which restarts the tick period in QEMU) and stop() spins
 * to the next tick edge and subtracts the spin. A small call overhead, calibrated on first
 * use, is subtracted too. Result: within -1..+2 instructions of the true count (the spin
 * loop is 4 instructions long), identical from run to run.
 *
 * The numbers are instructions, not cycles: QEMU models no pipeline, caches or wait states.
 * On hardware the same API would need DWT->CYCCNT instead.
 *
 * Uses SysTick and its interrupt (wraps of the 24-bit counter are counted in
 * SysTick_Handler), so firmware must not use SysTick for anything else. The interrupt's own
 * 5 instructions per wrap (every 2^24 ticks = 671 M instructions) are part of the count.
 * One measurement at a time: start/stop do not nest. */
#ifndef CCGE_FW_INSTR_COUNT_H
#define CCGE_FW_INSTR_COUNT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CCGE_FW_SYSTICK_HZ 25000000u /* mps2 SYSCLK, SysTick with CLKSOURCE = processor */
#define CCGE_FW_INSTR_PER_TICK 40u   /* 1e9 ns/s / 25 MHz, with 1 instruction = 1 ns */

/* Begin a measurement (restarts SysTick). The first call also configures SysTick and
 * calibrates (~2000 instructions). */
void ccge_fw_count_start(void);
/* Instructions executed since ccge_fw_count_start(), measurement overhead removed.
 * Saturates at UINT32_MAX (~4.3 s of emulated time); use the 64-bit form beyond that. */
uint32_t ccge_fw_count_stop(void);
uint64_t ccge_fw_count_stop64(void);

/* The per-measurement overhead (instructions) that stop() subtracts. */
uint32_t ccge_fw_count_overhead(void);

/* For tests of the wrap handling only: a smaller SysTick reload (1..0xFFFFFF) makes the
 * counter wrap every (reload + 1) ticks. Reconfigures and recalibrates. */
void ccge_fw_count_set_reload(uint32_t reload);

#ifdef __cplusplus
}
#endif

#endif /* CCGE_FW_INSTR_COUNT_H */
