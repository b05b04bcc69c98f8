/* fw_fault: a fault must end the run with its own exit code instead of locking up.
 * FW_FAULT selects the fault: 1 = undefined instruction (UsageFault), 2 = integer division
 * by zero (UsageFault, DIV_0_TRP is set by the startup), 3 = abort(). */
#include <stdint.h>
#include <stdlib.h>

#include "ccge_fw/semihosting.h"

int main(void) {
  ccge_fw_write("fw_fault: faulting on purpose\n");
#if FW_FAULT == 1
  __asm__ volatile("udf #0");
#elif FW_FAULT == 2
  volatile uint32_t num = 7u, den = 0u; /* volatile: GCC must emit the udiv */
  volatile uint32_t q = num / den;
  (void)q;
#elif FW_FAULT == 3
  abort();
#else
#error "define FW_FAULT"
#endif
  ccge_fw_write("fw_fault: no fault\n");
  return 0;
}
