// The two-core runtime's building blocks on the target (single-threaded here: the point is
// that they compile for Cortex-M with 32-bit atomics only and behave the same): the SPSC
// queue fills, drops and counts, keeps order across the 32-bit index wrap-around and drains in
// batches; the parameter snapshot hands out the newest publication once and refuses a
// damaged one. Nothing touches the heap.
#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

namespace {

struct Transition {
  float obs[20];
  float action[4];
  float reward;
  std::uint32_t step;
};
Transition make(std::uint32_t step) {
  Transition t{};
  for (int i = 0; i < 20; ++i) t.obs[i] = static_cast<float>(step) + static_cast<float>(i);
  t.action[0] = -static_cast<float>(step);
  t.reward = 0.5f * static_cast<float>(step);
  t.step = step;
  return t;
}
bool same(const Transition& t, std::uint32_t step) {
  const Transition e = make(step);
  for (int i = 0; i < 20; ++i)
    if (t.obs[i] != e.obs[i]) return false;
  return t.step == step && t.action[0] == e.action[0] && t.reward == e.reward;
}

ccge::runtime::SpscQueue<Transition, 32> g_queue;
ccge::runtime::SpscQueue<Transition, 8> g_wrapping(0xFFFFFFF0u);
constexpr std::size_t kParams = 1000;
ccge::runtime::Snapshot<kParams> g_snapshot;
ccge::runtime::Snapshot<kParams, ccge::runtime::Crc32Checksum> g_snapshot_crc;
float g_params[kParams];

float param(std::uint64_t version, std::size_t i) {
  return static_cast<float>((version * 977u + i) & 0xFFFFu);
}

template <typename S>
int check_snapshot(S& snap) {
  using ccge::runtime::PollStatus;
  if (snap.poll_into(g_params).status != PollStatus::Unchanged) return 1;
  for (std::uint64_t v = 1; v <= 5; ++v)
    snap.publish(v, 10 * v, [v](float* d) {
      for (std::size_t i = 0; i < kParams; ++i) d[i] = param(v, i);
    });
  auto r = snap.poll_into(g_params);
  if (r.status != PollStatus::Updated || r.version != 5 || r.stamp != 50) return 2;
  for (std::size_t i = 0; i < kParams; ++i)
    if (g_params[i] != param(5, i)) return 3;
  if (snap.poll_into(g_params).status != PollStatus::Unchanged) return 4;
  snap.publish(6, 60, [](float* d) {
    for (std::size_t i = 0; i < kParams; ++i) d[i] = param(6, i);
  });
  for (int s = 0; s < 3; ++s) snap.slot_data_for_testing(s)[123] += 1.0f;
  r = snap.poll_into(g_params);
  if (r.status != PollStatus::Corrupt || r.version != 5 || g_params[0] != param(5, 0)) return 5;
  return 0;
}

}  // namespace

int main() {
  const std::uint32_t heap_before = ccge_fw_heap_requests();
  // Fill past capacity: the overflow is dropped and counted.
  for (std::uint32_t s = 0; s < 40; ++s) g_queue.try_push(make(s));
  if (g_queue.size_approx() != 32 || g_queue.drops() != 8) return 10;
  Transition t{};
  for (std::uint32_t s = 0; s < 32; ++s)
    if (!g_queue.try_pop(t) || !same(t, s)) return 11;
  if (g_queue.try_pop(t)) return 12;
  // Interleaved pushes and batched pops across the index wrap-around.
  std::uint32_t next_push = 0, next_pop = 0, bad = 0, attempts = 0;
  for (int round = 0; round < 20; ++round) {
    for (int k = 0; k < 1 + round % 8; ++k, ++attempts)
      if (g_wrapping.try_push(make(next_push))) ++next_push;
    g_wrapping.consume([&](const Transition& x) { bad += same(x, next_pop++) ? 0 : 1; }, 5);
  }
  g_wrapping.consume([&](const Transition& x) { bad += same(x, next_pop++) ? 0 : 1; });
  if (bad != 0 || next_pop != next_push || g_wrapping.drops() != attempts - next_push ||
      g_wrapping.drops() == 0)
    return 13;

  if (const int e = check_snapshot(g_snapshot); e != 0) return 20 + e;
  if (const int e = check_snapshot(g_snapshot_crc); e != 0) return 30 + e;
  if (ccge_fw_heap_requests() != heap_before) return 40;

  ccge_fw_write("fw_runtime: ok, queue of ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(g_queue)));
  ccge_fw_write(" bytes, snapshot of ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(g_snapshot)));
  ccge_fw_write(" bytes\n");
  return 0;
}
