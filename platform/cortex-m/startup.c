/* Cortex-M4F/M7 startup for the QEMU mps2 boards (linker script mps2.ld).
 * Linked with -nostartfiles, so this file is the whole C runtime start: vector table,
 * reset, fault reporting, and the newlib hooks the firmware needs (_init/_fini, _exit,
 * _sbrk, __assert_func, abort). It must be linked whole-archive (ccge_add_firmware does)
 * so that these definitions win over the libc/libnosys ones. */
#include <assert.h>
#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

/* Linker script symbols (mps2.ld). */
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[];
extern uint32_t __stack_top[];

extern int main(void);
extern void __libc_init_array(void);

void Reset_Handler(void);
void ccge_fw_reset_c(void) __attribute__((noreturn, used));
void ccge_fw_fault_report(const uint32_t* frame, uint32_t code) __attribute__((noreturn, used));
void NMI_Handler(void);
void HardFault_Handler(void);
void MemManage_Handler(void);
void BusFault_Handler(void);
void UsageFault_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void); /* instr_count.c */

/* System control block registers used here. */
#define SCB_CPACR (*(volatile uint32_t*)0xE000ED88u)
#define SCB_SHCSR (*(volatile uint32_t*)0xE000ED24u)
#define SCB_CCR (*(volatile uint32_t*)0xE000ED14u)
#define SCB_CFSR (*(volatile uint32_t*)0xE000ED28u)
#define SCB_HFSR (*(volatile uint32_t*)0xE000ED2Cu)

/* ---- Vector table ------------------------------------------------------------------ */

/* Entry 0 is a data address (initial MSP), the rest are code: a union keeps both
 * without an object-to-function pointer cast (which ISO C does not allow). */
typedef union {
  void (*handler)(void);
  const void* stack_top;
} ccge_fw_vector;

#define H(fn) \
  { .handler = fn }
#define D H(Default_Handler)
#define D8 D, D, D, D, D, D, D, D

/* 16 system exceptions + the 32 external interrupts QEMU's mps2 boards have. */
__attribute__((section(".isr_vector"), used)) const ccge_fw_vector ccge_fw_vectors[16 + 32] = {
    {.stack_top = __stack_top},
    H(Reset_Handler),
    H(NMI_Handler),
    H(HardFault_Handler),
    H(MemManage_Handler),
    H(BusFault_Handler),
    H(UsageFault_Handler),
    {.handler = NULL}, /* 7-10: reserved */
    {.handler = NULL},
    {.handler = NULL},
    {.handler = NULL},
    D,                 /* 11: SVCall */
    D,                 /* 12: DebugMonitor */
    {.handler = NULL}, /* 13: reserved */
    D,                 /* 14: PendSV */
    H(SysTick_Handler),
    D8, /* 16-47: IRQ 0-31 */
    D8,
    D8,
    D8,
};

#undef D8
#undef D
#undef H

/* ---- Reset --------------------------------------------------------------------------- */

/* The FPU must be on before the first FP instruction, and with -mfloat-abi=hard GCC may
 * use s-registers anywhere in a C function (even for spilling integers), so the enable
 * is done in asm before any compiled code runs. */
__attribute__((naked, noreturn)) void Reset_Handler(void) {
  __asm__ volatile(
      "movw r0, #0xED88\n"
      "movt r0, #0xE000\n" /* CPACR */
      "ldr  r1, [r0]\n"
      "orr  r1, r1, #(0xF << 20)\n" /* CP10, CP11: full access */
      "str  r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "b    ccge_fw_reset_c\n");
}

void ccge_fw_reset_c(void) {
  const uint32_t* src = _sidata;
  for (uint32_t* dst = _sdata; dst < _edata;) *dst++ = *src++;
  for (uint32_t* dst = _sbss; dst < _ebss;) *dst++ = 0u;

  /* Report MemManage/BusFault/UsageFault as themselves instead of escalated HardFaults,
   * and trap integer division by zero (silently 0 otherwise) so tests catch it. */
  SCB_SHCSR |= (1u << 16) | (1u << 17) | (1u << 18);
  SCB_CCR |= 1u << 4; /* DIV_0_TRP */
  __asm__ volatile("dsb\n isb" ::: "memory");

  __libc_init_array();
  ccge_fw_exit(main());
}

/* __libc_init_array calls _init after .preinit_array; crti/crtn are not linked. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

/* exit() ends in _exit; libnosys' version spins forever. */
void _exit(int code) __attribute__((noreturn));
void _exit(int code) { ccge_fw_exit(code); }

/* newlib's abort() goes through raise()/_kill (libnosys stubs, linker warnings) before
 * _exit(1). std::terminate and libstdc++'s throw sites under -fno-exceptions land here. */
void abort(void) {
  ccge_fw_write("ccge_fw: abort()\n");
  ccge_fw_exit(CCGE_FW_EXIT_ABORT);
}

/* ---- No heap ---------------------------------------------------------------------------- */

static volatile uint32_t heap_requests;

uint32_t ccge_fw_heap_requests(void) { return heap_requests; }

/* The project forbids heap use on firmware. Failing every request (instead of hanging or
 * silently succeeding) makes malloc return NULL, so a stray allocation is visible. */
void* _sbrk(ptrdiff_t increment);
void* _sbrk(ptrdiff_t increment) {
  (void)increment;
  heap_requests = heap_requests + 1u;
  errno = ENOMEM;
  return (void*)-1;
}

/* ---- assert() ------------------------------------------------------------------------- */

/* newlib's default prints via stdio and then hangs in _exit under nosys. */
void __assert_func(const char* file, int line, const char* func, const char* expr) {
  ccge_fw_write("assertion failed: ");
  ccge_fw_write(expr);
  ccge_fw_write(" at ");
  ccge_fw_write(file);
  ccge_fw_write(":");
  ccge_fw_write_i32(line);
  if (func != NULL) {
    ccge_fw_write(" in ");
    ccge_fw_write(func);
  }
  ccge_fw_write("\n");
  ccge_fw_exit(CCGE_FW_EXIT_ASSERT);
}

/* ---- Faults ------------------------------------------------------------------------------ */

/* Each handler passes the stacked exception frame (MSP or PSP, per EXC_RETURN bit 2) and its
 * own exit code to the C reporter, so the faulting PC can be printed. */
#define CCGE_FW_FAULT_HANDLER(name, code)  \
  __attribute__((naked)) void name(void) { \
    __asm__ volatile(                      \
        "tst   lr, #4\n"                   \
        "ite   eq\n"                       \
        "mrseq r0, msp\n"                  \
        "mrsne r0, psp\n"                  \
        "movs  r1, #" #code                \
        "\n"                               \
        "b     ccge_fw_fault_report\n");   \
  }

/* Literal numbers because they are pasted into asm; kept equal to enum ccge_fw_exit_code
 * by the static asserts below. */
CCGE_FW_FAULT_HANDLER(NMI_Handler, 101)
CCGE_FW_FAULT_HANDLER(HardFault_Handler, 102)
CCGE_FW_FAULT_HANDLER(MemManage_Handler, 103)
CCGE_FW_FAULT_HANDLER(BusFault_Handler, 104)
CCGE_FW_FAULT_HANDLER(UsageFault_Handler, 105)
CCGE_FW_FAULT_HANDLER(Default_Handler, 106)

_Static_assert(CCGE_FW_EXIT_NMI == 101 && CCGE_FW_EXIT_HARDFAULT == 102 &&
                   CCGE_FW_EXIT_MEMMANAGE == 103 && CCGE_FW_EXIT_BUSFAULT == 104 &&
                   CCGE_FW_EXIT_USAGEFAULT == 105 && CCGE_FW_EXIT_UNEXPECTED == 106,
               "fault handler exit codes out of sync with runtime.h");

void ccge_fw_fault_report(const uint32_t* frame, uint32_t code) {
  static const char* const names[] = {"NMI",      "HardFault",  "MemManage",
                                      "BusFault", "UsageFault", "unexpected exception"};
  uint32_t ipsr;
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  ccge_fw_write("ccge_fw: ");
  ccge_fw_write(names[code - CCGE_FW_EXIT_NMI]);
  ccge_fw_write(" (exception ");
  ccge_fw_write_u32(ipsr & 0x1FFu);
  ccge_fw_write(") pc=");
  ccge_fw_write_hex32(frame[6]);
  ccge_fw_write(" lr=");
  ccge_fw_write_hex32(frame[5]);
  ccge_fw_write(" cfsr=");
  ccge_fw_write_hex32(SCB_CFSR);
  ccge_fw_write(" hfsr=");
  ccge_fw_write_hex32(SCB_HFSR);
  ccge_fw_write("\n");
  ccge_fw_exit((int)code);
}
