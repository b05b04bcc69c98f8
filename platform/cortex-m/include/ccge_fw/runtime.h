/* What the Cortex-M startup (startup.c) guarantees and reports. */
#ifndef CCGE_FW_RUNTIME_H
#define CCGE_FW_RUNTIME_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Exit codes used by the runtime itself; main()'s return value is passed through as is,
 * so tests should return small codes (< 100) of their own. */
enum ccge_fw_exit_code {
  CCGE_FW_EXIT_ASSERT = 100, /* failed assert() (__assert_func) */
  CCGE_FW_EXIT_NMI = 101,
  CCGE_FW_EXIT_HARDFAULT = 102,
  CCGE_FW_EXIT_MEMMANAGE = 103,
  CCGE_FW_EXIT_BUSFAULT = 104,
  CCGE_FW_EXIT_USAGEFAULT = 105, /* includes undefined instruction and integer divide by 0 */
  CCGE_FW_EXIT_UNEXPECTED = 106, /* any other exception or interrupt */
  CCGE_FW_EXIT_ABORT = 107       /* abort(), std::terminate() */
};

/* Number of times _sbrk was called. The firmware has no heap: _sbrk always fails with
 * ENOMEM, so malloc/new return NULL (or terminate). Non-zero means something tried. */
uint32_t ccge_fw_heap_requests(void);

#ifdef __cplusplus
}
#endif

#endif /* CCGE_FW_RUNTIME_H */
