// The replay store on the target: a kilobyte-sized ring (64 entries of a 20-input, 4-action
// task), filled past capacity, sampled; checks the ring order, that samples come only from
// held entries, and that nothing touched the heap. Then the same store as a reservoir: filled
// far past capacity it still holds 64 distinct transitions, spread over the whole history (the
// reservoir's 64-bit draw and its modulo run on the 32-bit core as on the host: the held set is
// the host's for the same seed, checked by its sum).
#include "ccge/rl/replay.hpp"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

namespace {
using Store = ccge::rl::ReplayBuffer<float, 20, 4, 64>;
Store g_store;
Store g_reservoir;
Store::Sample<16> g_batch;
bool g_seen[1000];

// The sum of the transition numbers a reservoir of 64 holds after 1000 insertions with seed 5:
// the host's value (tests/test_replay.cpp computes the same store).
constexpr std::uint32_t kReservoirSum = 31948;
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
  g_reservoir.set_policy(ccge::rl::ReplayPolicy::Reservoir, 5);
  for (int n = 0; n < 1000; ++n) {
    o[0] = static_cast<float>(n);
    if (!g_reservoir.insert(o, a, a, 0.5f, o, false, false)) return 6;
  }
  if (g_reservoir.size() != 64 || g_reservoir.inserted() != 1000u) return 7;
  std::uint32_t sum = 0, early = 0;
  for (int slot = 0; slot < 64; ++slot) {
    const int n = static_cast<int>(g_reservoir.observation_at(slot)[0]);
    if (n < 0 || n >= 1000 || g_seen[n]) return 8;  // 64 distinct transitions
    g_seen[n] = true;
    sum += static_cast<std::uint32_t>(n);
    early += n < 500 ? 1u : 0u;
  }
  if (early == 0 || sum != kReservoirSum) return 9;  // not just the newest; the host's set
  if (ccge_fw_heap_requests() != heap_before) return 5;
  ccge_fw_write("fw_replay: ok, store of ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(Store)));
  ccge_fw_write(" bytes\n");
  return 0;
}
