// The learner on the target: CCGE (explicit uncertainty) learning Pendulum with a hand-written
// energy-pumping oracle, on a kilobyte-sized replay ring and a 16-unit network, with rollouts,
// updates and a checkpoint round trip. Checks that every statistic stays finite, that the
// updates ran and were not rejected, that the checkpoint restores bit for bit, and that nothing
// touched the heap. It shows that the whole learner builds for Cortex-M; it is not a claim
// that such a small budget learns the task.
#include <array>
#include <cmath>
#include <cstring>

#include "ccge/control/oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"
#include "ccge_sim/pendulum.hpp"

namespace {

using L = ccge::rl::Learner<float, 3, 1, 16, 8>;

// Swing up by pumping energy (torque along theta_dot), then a PD hold near the top.
std::array<float, 1> pendulum_oracle(const float* obs) {
  const float cos_t = obs[0], sin_t = obs[1], theta_dot = obs[2];
  float u = cos_t > 0.9f ? -(2.0f * sin_t + 0.5f * theta_dot) : (theta_dot >= 0.0f ? 1.0f : -1.0f);
  u = u > 1.0f ? 1.0f : (u < -1.0f ? -1.0f : u);
  return {u};
}

auto g_oracle = ccge::control::make_oracle<1>(pendulum_oracle);
using Loop = ccge::rl::TrainingLoop<ccge::sim::Pendulum, decltype(g_oracle), L, 256>;

L g_learner;
L g_restored;
ccge::sim::Pendulum g_env;
Loop g_loop(g_env, g_oracle, g_learner, [] {
  ccge::rl::TrainingConfig c;
  c.learning_starts = 32;
  return c;
}());
std::uint8_t g_blob[L::kStateBytes];
std::uint8_t g_blob2[L::kStateBytes];

}  // namespace

int main() {
  const std::uint32_t heap_before = ccge_fw_heap_requests();
  if (!g_loop.ok()) return 1;
  for (int i = 0; i < 400; ++i) g_loop.step();  // two episodes, 368 updates
  const ccge::rl::LearnerStats& s = g_learner.stats();
  if (s.critic_steps != 369 || s.actor_steps != 369) return 2;
  if (s.rejected_critic_steps + s.rejected_actor_steps + s.rejected_alpha_steps != 0) return 3;
  const float values[] = {s.critic_loss, s.uncertainty_loss, s.actor_loss,
                          s.alpha,       s.mean_q,           s.mean_uncertainty};
  for (float v : values)
    if (!std::isfinite(v)) return 4;
  if (s.decisions != 400 || s.oracle_decisions == 0) return 5;  // the oracle guided some steps

  if (g_learner.save(g_blob, sizeof(g_blob)) != L::kStateBytes) return 6;
  if (g_restored.load(g_blob, sizeof(g_blob)) != L::LoadError::Ok) return 7;
  g_restored.save(g_blob2, sizeof(g_blob2));
  if (std::memcmp(g_blob, g_blob2, sizeof(g_blob)) != 0) return 8;
  g_blob[100] ^= 1;
  if (g_restored.load(g_blob, sizeof(g_blob)) != L::LoadError::Corrupt) return 9;

  if (ccge_fw_heap_requests() != heap_before) return 10;
  ccge_fw_write("fw_learner: ok, learner ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(L)));
  ccge_fw_write(" bytes, loop with replay ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(Loop)));
  ccge_fw_write(" bytes, oracle steps ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(s.oracle_decisions));
  ccge_fw_write("/400\n");
  return 0;
}
