/* Minimal ARM semihosting (bkpt 0xAB) for firmware tests under QEMU or a debugger.
 *
 * Without a semihosting host attached (a bare board, no debugger) the bkpt escalates to
 * HardFault, so firmware built with this layer is for test/benchmark images only.
 * Output goes to QEMU's stderr; no printf, no heap, no float formatting from newlib. */
#ifndef CCGE_FW_SEMIHOSTING_H
#define CCGE_FW_SEMIHOSTING_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Write a NUL-terminated string (SYS_WRITE0). */
void ccge_fw_write(const char* s);
/* Decimal unsigned / signed, and "0x%08x"-style hex. */
void ccge_fw_write_u32(uint32_t v);
void ccge_fw_write_i32(int32_t v);
void ccge_fw_write_u64(uint64_t v);
void ccge_fw_write_hex32(uint32_t v);
/* Fixed-point rendering of a float with `decimals` digits after the point (clamped to 6),
 * using only single-precision FPU maths; |v| >= 2^32 prints as "big", NaN as "nan". */
void ccge_fw_write_f32(float v, unsigned decimals);

/* Stop the program with an exit status the host process returns (SYS_EXIT_EXTENDED with
 * ADP_Stopped_ApplicationExit), so ctest sees it. QEMU truncates it to 8 bits.
 * Non-zero codes are echoed on the console first. */
__attribute__((noreturn)) void ccge_fw_exit(int code);

#ifdef __cplusplus
}
#endif

#endif /* CCGE_FW_SEMIHOSTING_H */
