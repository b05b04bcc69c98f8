// The replay store on the target: a kilobyte-sized ring (64 entries of a 20-input, 4-action
// task), filled past capacity, sampled; checks the ring order, that samples come only from
// held entries, and that nothing touched the heap.
#include "ccge/rl/replay.hpp"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

namespace {
using Store = ccge::rl::ReplayBuffer<float, 20, 4, 64>;
Store g_store;
Store::Sample<16> g_batch;
}  // namespace

int main() {
  const std::uint32_t heap_before = ccge_fw_heap_requests();
  Store::Observation o{};
  Store::Action a{};
  for (int n = 0; n < 200; ++n) {
    o[0] = static_cast<float>(n);
    if (!g_store.insert(o, a, a, 0.5f, o, false, n % 9 == 0)) return 1;
  }
  if (g_store.size() != 64 || g_store.observation_at(g_store.slot_of(0))[0] != 136.0f) return 2;
  ccge::Rng rng(3);
  for (int r = 0; r < 50; ++r) {
    if (!g_store.sample(rng, g_batch)) return 3;
    for (int j = 0; j < 16; ++j) {
      const float n = g_batch.observation(0, j);
      if (n < 136.0f || n > 199.0f) return 4;  // only the 64 newest are held
    }
  }
  if (ccge_fw_heap_requests() != heap_before) return 5;
  ccge_fw_write("fw_replay: ok, store of ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(Store)));
  ccge_fw_write(" bytes\n");
  return 0;
}
