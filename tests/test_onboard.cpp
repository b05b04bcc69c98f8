// The onboard halves (ccge/rl/onboard.hpp) against TrainingLoop (training.hpp) as the
// reference: driven in lockstep by a simulator outside them (QuadX-Hover here), they make
// the same actions and end with the same learner, bit for bit, as TrainingLoop's control half
// acting with a RolloutPolicy whose parameters follow the learner with the onboard schedule
// (a transition is complete only when the next observation arrives, so its updates run after
// that observation has been acted on; at an episode end, before the next episode starts).
// Also: evaluation episodes between training steps change nothing of the training, and a full
// queue drops (and counts) transitions instead of waiting.
#include "ccge/rl/onboard.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

constexpr int kObs = 23, kAct = 4, kHidden = 16, kBatch = 8, kCritics = 2;
constexpr std::size_t kQueue = 8;
constexpr int kSlots = 4096;
using L = ccge::rl::Learner<float, kObs, kAct, kHidden, kBatch, kCritics>;
using Oracle = ccge::control::QuadXPidOracle;
using Control = ccge::rl::OnboardControl<kObs, kAct, kHidden, kCritics, Oracle, kQueue>;
using Learning = ccge::rl::OnboardLearning<L, kSlots, kQueue>;
using Loop = ccge::rl::TrainingLoop<ccge::sim::QuadXHover, Oracle, L, kSlots>;
using Policy = Control::Policy;

constexpr std::uint64_t kActingSeed = 0x5eed;

ccge::rl::LearnerConfig learner_config() {
  ccge::rl::LearnerConfig c;
  c.seed = 3;
  return c;
}
ccge::rl::TrainingConfig training_config() {
  ccge::rl::TrainingConfig t;
  t.learning_starts = 100;
  t.random_steps = 40;
  t.env_seed = 11;
  t.sample_seed = 12;
  return t;
}
Oracle make_oracle() { return Oracle(1.0f / 40.0f, ccge::control::QuadXOracleGains::hover()); }

// The onboard pair, driven as the SITL host drives the target: a Step per observation, the
// learner's turn after each.
struct OnboardRun {
  ccge::sim::QuadXHover env, eval_env;
  Oracle oracle = make_oracle();
  Control::Queue queue;
  Control::ParamSnapshot snapshot;
  Control control{oracle, queue, snapshot};
  Learning learning{queue, snapshot};
  std::vector<float> params = std::vector<float>(L::kRolloutParams);
  std::vector<std::array<float, kAct>> actions;

  OnboardRun() {
    learning.reset(learner_config(), training_config());
    learning.learner().export_rollout_parameters(params.data());
    control.reset(learner_config(), training_config(), kActingSeed, params.data());
  }

  // Flies training actions until `count` have been taken; with eval_every > 0, flies one
  // evaluation episode (deterministic, on another env) every eval_every training steps.
  void run(int count, int eval_every = 0) {
    std::uint64_t episode = 0;
    auto obs = env.reset(ccge::rl::episode_seed(training_config().env_seed, episode));
    ccge::rl::OnboardStep s;
    s.episode_start = true;
    std::uint32_t step = 0;
    for (int taken = 0; taken < count;) {
      s.step = step++;
      s.observation = obs.data();
      const auto out = control.step(s);
      learning.run_locked();
      if (!out.acted) {
        obs = env.reset(ccge::rl::episode_seed(training_config().env_seed, ++episode));
        s = {};
        s.episode_start = true;
        continue;
      }
      actions.push_back(out.action);
      ++taken;
      if (eval_every > 0 && taken % eval_every == 0) fly_eval(static_cast<int>(taken));
      const auto r = env.step(out.action);
      obs = r.observation;
      s = {};
      s.reward = r.reward;
      s.terminated = r.terminated;
      s.truncated = r.truncated;
    }
  }

  void fly_eval(int index) {
    auto obs = eval_env.reset(ccge::rl::episode_seed(1000003, static_cast<std::uint64_t>(index)));
    ccge::rl::OnboardStep e;
    e.evaluate = e.episode_start = true;
    for (;;) {
      e.observation = obs.data();
      const auto out = control.step(e);
      EXPECT_TRUE(out.acted);
      EXPECT_FALSE(out.transition_sent);
      const auto r = eval_env.step(out.action);
      obs = r.observation;
      e = {};
      e.evaluate = true;
      if (r.terminated || r.truncated) {
        e.observation = obs.data();
        e.terminated = r.terminated;
        e.truncated = r.truncated;
        EXPECT_FALSE(control.step(e).acted);
        return;
      }
    }
  }
};

// TrainingLoop with the onboard schedule.
struct ReferenceRun {
  ccge::sim::QuadXHover env;
  Oracle oracle = make_oracle();
  L learner{learner_config()};
  Loop loop{env, oracle, learner, training_config()};
  Policy policy;
  ccge::Rng warm_up{kActingSeed ^ ccge::rl::kWarmUpStreamMix};
  std::vector<float> params = std::vector<float>(L::kRolloutParams);
  std::vector<std::array<float, kAct>> actions;

  ReferenceRun() {
    const auto c = learner_config();
    policy.configure({c.uncertainty, c.lambda, c.q_epsilon}, ccge::rl::uses_guidance(c.oracle));
    policy.rng().seed(kActingSeed);
    sync();
  }
  void sync() {
    learner.export_rollout_parameters(params.data());
    policy.import_parameters(params.data());
  }
  void run(int count) {
    Loop::Transition pending{}, t{};
    bool have_pending = false;
    for (int k = 0; k < count; ++k) {
      const bool ended = loop.act_and_step(policy, warm_up, t);
      actions.push_back(t.action);
      if (have_pending) loop.learn(pending);
      if (ended) loop.learn(t);
      have_pending = !ended;
      pending = t;
      sync();
    }
  }
};

TEST(Onboard, LockstepMatchesTheTrainingLoopBitForBit) {
  auto onboard = std::make_unique<OnboardRun>();
  auto reference = std::make_unique<ReferenceRun>();
  constexpr int kSteps = 1300;  // at least three Hover episodes (of at most 400 steps)
  onboard->run(kSteps);
  reference->run(kSteps);
  ASSERT_EQ(onboard->actions.size(), reference->actions.size());
  for (std::size_t i = 0; i < onboard->actions.size(); ++i)
    ASSERT_EQ(onboard->actions[i], reference->actions[i]) << "action " << i;
  const auto& a = onboard->learning.learner().stats();
  const auto& b = reference->learner.stats();
  EXPECT_GT(a.updates, 400u);
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_GT(reference->loop.episodes(), 2u);
  // The learner's state: every parameter, target and optimizer moment (its checkpoint).
  std::vector<std::uint8_t> sa(L::kStateBytes), sb(L::kStateBytes);
  ASSERT_EQ(onboard->learning.learner().save(sa.data(), sa.size()), L::kStateBytes);
  ASSERT_EQ(reference->learner.save(sb.data(), sb.size()), L::kStateBytes);
  // The statistics differ in the rollout counters (the reference's learner did not act);
  // compare the rest of the state: parameters, optimizers, random stream.
  const std::size_t stats_at =
      L::kHeaderBytes + L::kStateBodyBytes - sizeof(ccge::rl::LearnerStats);
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), stats_at), 0);
  EXPECT_EQ(onboard->learning.replay().size(), reference->loop.replay().size());
  EXPECT_EQ(onboard->control.counts().discontinuities, 0u);
  EXPECT_EQ(onboard->control.counts().transitions_dropped, 0u);
  // Every publication but the last (its update ran after the last step) was picked up.
  EXPECT_EQ(onboard->control.counts().pickups + 1, a.updates);
}

TEST(Onboard, EvaluationEpisodesLeaveTrainingUnchanged) {
  auto plain = std::make_unique<OnboardRun>();
  auto with_eval = std::make_unique<OnboardRun>();
  plain->run(400);
  with_eval->run(400, 150);
  EXPECT_EQ(plain->actions, with_eval->actions);
  std::vector<float> pa(L::kRolloutParams), pb(L::kRolloutParams);
  plain->learning.learner().export_rollout_parameters(pa.data());
  with_eval->learning.learner().export_rollout_parameters(pb.data());
  EXPECT_EQ(pa, pb);
  EXPECT_GT(with_eval->control.counts().eval_steps, 2u);
  EXPECT_EQ(with_eval->control.counts().training_steps, plain->control.counts().training_steps);
}

TEST(Onboard, AFullQueueDropsAndCountsInsteadOfWaiting) {
  auto run = std::make_unique<OnboardRun>();
  float obs[kObs] = {};
  ccge::rl::OnboardStep s;
  s.episode_start = true;
  s.observation = obs;
  for (std::uint32_t k = 0; k < 20; ++k) {
    s.step = k;
    const auto out = run->control.step(s);  // the learner never runs
    ASSERT_TRUE(out.acted);
    s.episode_start = false;
  }
  EXPECT_EQ(run->control.counts().transitions_sent, kQueue);
  EXPECT_EQ(run->control.counts().transitions_dropped, 19 - kQueue);
  EXPECT_EQ(run->queue.drops(), 19 - kQueue);
  // A step that does not follow the last one forms no transition and is counted.
  s.step = 100;
  run->control.step(s);
  EXPECT_EQ(run->control.counts().discontinuities, 1u);
  EXPECT_EQ(run->learning.drain(), kQueue);
  EXPECT_EQ(run->learning.counts().transitions, kQueue);
  // The transitions taken out are the first ones, whole: s = s' = zeros, step numbers 0..7.
  EXPECT_EQ(run->learning.replay().size(), static_cast<int>(kQueue));
  EXPECT_EQ(run->learning.replay().shared_observations(), kQueue - 1);
}

}  // namespace
