// The small instantiations' learning, compiled once for every target (fuzz_sizes.hpp).
#include "fuzz_sizes.hpp"

namespace ccge::fuzz {

void learner_update(SmallLearner& l, const SmallLearner::Sample& batch) { l.update(batch); }

void learner_act(SmallLearner& l, const float* observation, const float* oracle_action) {
  (void)l.act(observation, oracle_action);
  (void)l.act(observation, nullptr);
  (void)l.act_deterministic(observation);
}

bool loop_step(SmallLoop& loop) { return loop.step(); }

}  // namespace ccge::fuzz
