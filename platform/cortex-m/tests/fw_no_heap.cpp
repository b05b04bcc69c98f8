// fw_no_heap: the firmware has no heap. _sbrk always fails, so malloc returns NULL instead
// of carving memory out of RAM, and every attempt is counted.
#include <cstdint>
#include <cstdlib>

#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

int main() {
  const std::uint32_t before = ccge_fw_heap_requests();
  void* volatile p = std::malloc(16);
  const std::uint32_t after = ccge_fw_heap_requests();
  ccge_fw_write("fw_no_heap: heap requests before malloc ");
  ccge_fw_write_u32(before);
  ccge_fw_write(", after ");
  ccge_fw_write_u32(after);
  ccge_fw_write(p == nullptr ? ", malloc(16) == NULL\n" : ", malloc(16) succeeded\n");
  return (before == 0u && after > 0u && p == nullptr) ? 0 : 1;
}
