// Deterministic evaluation episodes, shared by `ccge train` (every --eval-every steps) and
// `ccge eval` (a saved policy, and the task's oracle on the same episodes).
#pragma once

#include <cstdint>

#include "ccge/rl/training.hpp"

namespace ccge::host::train {

// Evaluation episode i starts from episode_seed(kEvalSeedBase, i): the same episodes for every
// evaluation of every run and seed, and for `ccge eval`.
inline constexpr std::uint64_t kEvalSeedBase = 1000003;

struct EpisodeOutcome {
  double episode_return = 0.0;
  int targets_reached = 0;
  bool terminated = false;  // crashed or left the dome (QuadX), never for Pendulum
  int length = 0;           // agent steps
};

// Flies evaluation episode `index` on env with policy(observation pointer) -> action.
template <typename Env, typename Policy>
EpisodeOutcome run_eval_episode(Env& env, int index, Policy&& policy) {
  auto obs = env.reset(rl::episode_seed(kEvalSeedBase, static_cast<std::uint64_t>(index)));
  EpisodeOutcome out;
  for (int length = 1;; ++length) {
    const auto r = env.step(policy(obs.data()));
    out.episode_return += static_cast<double>(r.reward);
    obs = r.observation;
    if (r.terminated || r.truncated) {
      out.targets_reached = r.info.targets_reached;
      out.terminated = r.terminated;
      out.length = length;
      return out;
    }
  }
}

}  // namespace ccge::host::train
