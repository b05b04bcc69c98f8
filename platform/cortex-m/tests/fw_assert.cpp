// fw_assert: a failing assert() must end the run with CCGE_FW_EXIT_ASSERT instead of
// hanging in newlib's _exit. Release builds define NDEBUG, hence the #undef.
#undef NDEBUG
#include <cassert>

#include "ccge_fw/semihosting.h"

int main() {
  volatile int x = 1;
  assert(x == 2 && "deliberately false");
  ccge_fw_write("fw_assert: assert did not fire\n");
  return 0;
}
