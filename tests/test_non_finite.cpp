// Non-finite values end to end: CCGE trains on QuadX-Hover through a task wrapper that puts NaN
// and infinities into the observations and the rewards it returns, at a given rate. Training
// must complete; every transition that carries an injected value must be refused by the replay
// store and counted, and every observation the policy is asked to act on and that carries one
// counted as rejected by the learner; afterwards no weight, target weight, offset, log alpha or
// optimizer moment may be non-finite, and the deterministic policy's evaluations stay finite.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

using ccge::rl::LearnerConfig;
using ccge::rl::TrainingConfig;

// QuadX-Hover whose returned observations and rewards are poisoned at `rate`: one component
// of an observation becomes NaN, +inf or -inf; or the reward does. It counts what it did.
class PoisonedHover {
 public:
  using Inner = ccge::sim::QuadXHover;
  static constexpr int kObservationSize = Inner::kObservationSize;
  static constexpr int kActionSize = Inner::kActionSize;
  using Observation = Inner::Observation;
  using Action = Inner::Action;
  using Result = Inner::Result;

  PoisonedHover(double rate, std::uint64_t seed) : rate_(rate), rng_(seed) {}

  Observation reset(std::uint64_t seed) {
    Observation o = inner_.reset(seed);
    poison_observation(o);
    last_observation_bad_ = !finite(o);
    return o;
  }

  Result step(const Action& a) {
    Result r = inner_.step(a);
    poison_observation(r.observation);
    if (rng_.uniform() < rate_) {
      r.reward = bad_value();
      ++poisoned_rewards_;
    }
    // The transition (previous observation, action, reward, this observation) carries an
    // injected value: the store must refuse it.
    const bool bad = last_observation_bad_ || !finite(r.observation) || !std::isfinite(r.reward);
    poisoned_transitions_ += bad ? 1 : 0;
    last_observation_bad_ = !finite(r.observation);
    // Observations the loop acts on next (none after the episode's last step).
    if (!(r.terminated || r.truncated) && last_observation_bad_) ++poisoned_acted_on_;
    return r;
  }

  int max_steps() const { return inner_.max_steps(); }
  std::uint64_t poisoned_observations() const { return poisoned_observations_; }
  std::uint64_t poisoned_rewards() const { return poisoned_rewards_; }
  std::uint64_t poisoned_transitions() const { return poisoned_transitions_; }
  // Poisoned observations the policy was asked to act on: the episodes' first observations
  // and every later one but an episode's last.
  std::uint64_t poisoned_acted_on() const { return poisoned_acted_on_ + poisoned_resets_; }

 private:
  static bool finite(const Observation& o) {
    for (float v : o)
      if (!std::isfinite(v)) return false;
    return true;
  }
  float bad_value() {
    const int kind = static_cast<int>(rng_.below(3));
    return kind == 0   ? std::numeric_limits<float>::quiet_NaN()
           : kind == 1 ? std::numeric_limits<float>::infinity()
                       : -std::numeric_limits<float>::infinity();
  }
  void poison_observation(Observation& o) {
    if (rng_.uniform() >= rate_) return;
    o[rng_.below(kObservationSize)] = bad_value();
    ++poisoned_observations_;
    if (inner_.step_count() == 0) ++poisoned_resets_;
  }

  Inner inner_;
  double rate_;
  ccge::Rng rng_;
  bool last_observation_bad_ = false;
  std::uint64_t poisoned_observations_ = 0, poisoned_rewards_ = 0, poisoned_transitions_ = 0;
  std::uint64_t poisoned_acted_on_ = 0, poisoned_resets_ = 0;
};

using HoverLearner = ccge::rl::Learner<float, 23, 4, 32, 32>;
using Oracle = ccge::control::QuadXPidOracle;
using Loop = ccge::rl::TrainingLoop<PoisonedHover, Oracle, HoverLearner, 8000>;

// Every float of the learner's state that must be finite: the parameter block (networks,
// targets, offsets, log alpha) and each optimizer's moments (after its integer prefix).
bool state_finite(const HoverLearner& learner, std::size_t& checked) {
  std::vector<std::uint8_t> state(HoverLearner::kStateBytes);
  if (learner.save(state.data(), state.size()) != state.size()) return false;
  auto floats_finite = [&](std::size_t from, std::size_t bytes) {
    for (std::size_t off = from; off + sizeof(float) <= from + bytes; off += sizeof(float)) {
      float v;
      std::memcpy(&v, state.data() + off, sizeof v);
      ++checked;
      if (!std::isfinite(v)) return false;
    }
    return true;
  };
  std::size_t at = HoverLearner::kHeaderBytes;
  bool ok = floats_finite(at, HoverLearner::kParameterBytes);
  at += HoverLearner::kParameterBytes;
  constexpr std::size_t kIntegers = 3 * sizeof(std::uint32_t);
  const std::size_t optimizers[] = {
      HoverLearner::ActorOptimizer::kStateBytes, HoverLearner::CriticOptimizer::kStateBytes,
      HoverLearner::CriticOptimizer::kStateBytes, HoverLearner::AlphaOptimizer::kStateBytes};
  for (std::size_t bytes : optimizers) {
    ok = ok && floats_finite(at + kIntegers, bytes - kIntegers);
    at += bytes;
  }
  return ok;
}

TEST(NonFinite, InjectedValuesAreRefusedCountedAndNeverReachTheLearner) {
  auto env = std::make_unique<PoisonedHover>(0.01, 77);
  auto oracle = std::make_unique<Oracle>(1.0f / 40.0f, ccge::control::QuadXOracleGains::hover());
  LearnerConfig c;
  c.seed = 3;
  auto learner = std::make_unique<HoverLearner>(c);
  TrainingConfig t;
  t.learning_starts = 200;
  t.env_seed = 11;
  t.sample_seed = 12;
  auto loop = std::make_unique<Loop>(*env, *oracle, *learner, t);
  ASSERT_TRUE(loop->ok());
  constexpr int kSteps = 6000;
  for (int i = 0; i < kSteps; ++i) loop->step();
  ASSERT_EQ(loop->env_steps(), static_cast<std::uint64_t>(kSteps));

  // Something was injected, of every kind.
  EXPECT_GT(env->poisoned_observations(), 50u);
  EXPECT_GT(env->poisoned_rewards(), 30u);
  // Every poisoned transition refused and counted; no other.
  EXPECT_EQ(loop->replay().rejected(), env->poisoned_transitions());
  EXPECT_EQ(loop->replay().size() + static_cast<int>(env->poisoned_transitions()), kSteps);
  // Every poisoned observation acted on counted by the learner (answered with the oracle).
  EXPECT_EQ(learner->stats().rejected_observations, env->poisoned_acted_on());
  EXPECT_GT(learner->stats().updates, 5000u);
  // The updates themselves never saw a non-finite value: none was refused.
  EXPECT_EQ(learner->stats().rejected_critic_steps, 0u);
  EXPECT_EQ(learner->stats().rejected_actor_steps, 0u);

  std::size_t checked = 0;
  EXPECT_TRUE(state_finite(*learner, checked));
  EXPECT_GT(checked, 20000u);  // every weight and moment of the 32-wide learner

  // The deterministic policy's evaluation episodes stay finite (clean episodes).
  ccge::sim::QuadXHover eval;
  for (int e = 0; e < 3; ++e) {
    auto obs = eval.reset(ccge::rl::episode_seed(1000003, static_cast<std::uint64_t>(e)));
    double ret = 0.0;
    for (;;) {
      const auto a = learner->act_deterministic(obs.data());
      for (float v : a) ASSERT_TRUE(std::isfinite(v));
      const auto r = eval.step(a);
      ret += static_cast<double>(r.reward);
      obs = r.observation;
      if (r.terminated || r.truncated) break;
    }
    EXPECT_TRUE(std::isfinite(ret));
  }
}

}  // namespace
