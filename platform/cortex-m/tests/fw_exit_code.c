/* fw_exit_code: main() returns 3. Registered with WILL_FAIL, so the test passes only if
 * the non-zero status really travels main() -> semihosting -> QEMU's exit status -> ctest. */
#include "ccge_fw/semihosting.h"

int main(void) {
  ccge_fw_write("fw_exit_code: returning 3 on purpose\n");
  return 3;
}
