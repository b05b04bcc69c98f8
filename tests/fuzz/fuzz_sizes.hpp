// The small instantiations the templated loaders are fuzzed at, shared by the targets and
// the seed generator (make_fuzz_seeds.cpp): a learner with 3 observations, 1 action, hidden
// 16, batch 8 and two critics; its actor (a 3-16-16-2 network) and rollout policy; a training
// loop on a counting task with a 16-transition store.
//
// Learning (an update, a loop step, a sampled action) is the expensive part of these
// templates to compile under the sanitizers: it is compiled once, in fuzz_sizes.cpp, and the
// targets call it through the functions declared at the end.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ccge/rl/learner.hpp"
#include "ccge/rl/rollout_policy.hpp"
#include "ccge/rl/training.hpp"

namespace ccge::fuzz {

using SmallLearner = rl::Learner<float, 3, 1, 16, 8>;
using SmallNet = SmallLearner::Actor;  // nn::Mlp<float, 3, 16, 16, 2, nn::ReLU>
using SmallPolicy = rl::RolloutPolicy<float, 3, 1, 16, 2>;
inline constexpr int kSmallCapacity = 16;

// Five steps an episode; the observation counts them. Odd seeds terminate, even ones truncate.
struct CountingTask {
  static constexpr int kObservationSize = 3;
  static constexpr int kActionSize = 1;
  struct Result {
    std::array<float, 3> observation;
    float reward;
    bool terminated, truncated;
  };
  int t = 0;
  std::uint64_t seed = 0;
  std::array<float, 3> reset(std::uint64_t s) {
    seed = s;
    t = 0;
    return {0.0f, static_cast<float>(s % 7) * 0.1f, 1.0f};
  }
  Result step(const std::array<float, 1>& a) {
    ++t;
    const float x = std::isfinite(a[0]) ? a[0] : 0.0f;
    return {{0.2f * static_cast<float>(t), x, 1.0f}, -x * x, t == 5 && (seed & 1) != 0, t == 5};
  }
};

using SmallLoop = rl::TrainingLoop<CountingTask, rl::NoOracle<1>, SmallLearner, kSmallCapacity>;

inline rl::LearnerConfig small_learner_config(std::uint64_t seed, rl::OracleUse oracle) {
  rl::LearnerConfig c;
  c.seed = seed;
  c.oracle = oracle;
  return c;
}
inline rl::TrainingConfig small_training_config() {
  rl::TrainingConfig c;
  c.learning_starts = 4;
  c.env_seed = 5;
  c.sample_seed = 6;
  return c;
}
inline rl::ScheduleConfig small_schedule(rl::ReplayPolicy p) {
  rl::ScheduleConfig s;
  s.replay = p;
  return s;
}

// Defined in fuzz_sizes.cpp.
void learner_update(SmallLearner& l, const SmallLearner::Sample& batch);
// One act() with the oracle's action, one without, one act_deterministic().
void learner_act(SmallLearner& l, const float* observation, const float* oracle_action);
bool loop_step(SmallLoop& loop);

}  // namespace ccge::fuzz
