// Fuzz target for the run state loader (decode_run, platform/host/src/checkpoint.cpp): the
// `ccge train` run inside checkpoint.bin (settings, schedule, evaluations, the best policy and
// the bootstrapped oracle; versions 1 to 4), on its bytes directly (it has no checksum of its
// own; fuzz_checkpoint reaches it through the container).
//
// Contracts checked: a run state that decodes satisfies the invariants decode_run documents
// (valid settings, a valid schedule, rows in step order, best-policy and oracle records that
// name an evaluation they hold), and re-encodes to exactly its bytes when in the current
// layout, or to a form that decodes to the same and re-encodes to itself. Allocation is
// bounded by the input (libFuzzer's -malloc_limit_mb catches a length field believed).
#include <cstddef>
#include <cstdint>

#include "checkpoint.hpp"
#include "fuzz_common.hpp"
#include "run_state_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ccge::host::train;
  RunSettings s;
  RunState st;
  if (decode_run(data, size, s, st).empty())
    ccge::fuzz::check_decoded_run("fuzz_run_state", data, size, s, st);
  return 0;
}
