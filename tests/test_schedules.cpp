// The training loop's roll-ins (core/include/ccge/rl/training.hpp: JSRL-random and AWAC's
// demonstrations), its reservoir store, and the bootstrapped oracle
// (core/include/ccge/rl/bootstrapped_oracle.hpp), on a small counting task whose oracle's
// action is recognisable: who acted at each step, when the updates ran, how many, and that a
// run checkpointed at an episode boundary and resumed equals the uninterrupted run.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "ccge/rl/bootstrapped_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge/rl/training.hpp"

namespace {

using ccge::rl::LearnerConfig;
using ccge::rl::OracleUse;
using ccge::rl::RollIn;
using ccge::rl::ScheduleConfig;
using ccge::rl::TrainingConfig;

// Episodes of kLength steps; the observation is (start, time), the reward -a^2.
struct CountingTask {
  static constexpr int kObservationSize = 2;
  static constexpr int kActionSize = 1;
  static constexpr int kLength = 10;
  using Observation = std::array<float, kObservationSize>;
  using Action = std::array<float, kActionSize>;
  struct Result {
    Observation observation;
    float reward;
    bool terminated, truncated;
  };
  int max_steps() const { return kLength; }
  Observation reset(std::uint64_t seed) {
    t = 0;
    start = static_cast<float>(seed % 1000) / 1000.0f;
    return {start, 0.0f};
  }
  Result step(const Action& a) {
    ++t;
    return {{start, 0.1f * static_cast<float>(t)}, -a[0] * a[0], false, t >= kLength};
  }
  int t = 0;
  float start = 0.0f;
};

// The same task without a step limit it can report.
struct UnlimitedTask : CountingTask {
  int max_steps() const = delete;
};

constexpr float kOracleAction = 0.5f;

struct CountingOracle {
  void reset() { ++resets; }
  std::array<float, 1> step(const float*) {
    ++steps;
    return {kOracleAction};
  }
  int resets = 0, steps = 0;
};

using SmallLearner = ccge::rl::Learner<float, 2, 1, 8, 4>;
template <int Capacity = 1000>
using Loop = ccge::rl::TrainingLoop<CountingTask, CountingOracle, SmallLearner, Capacity>;

LearnerConfig sac_config(ccge::rl::ActorLoss loss = ccge::rl::ActorLoss::Sac) {
  LearnerConfig c;
  c.oracle = OracleUse::Off;
  c.actor_loss = loss;
  c.seed = 5;
  return c;
}

TrainingConfig training_config() {
  TrainingConfig t;
  t.learning_starts = 8;
  t.env_seed = 11;
  t.sample_seed = 12;
  return t;
}

template <typename L>
std::vector<std::uint8_t> learner_state(const L& l) {
  std::vector<std::uint8_t> out(L::kStateBytes);
  l.save(out.data(), out.size());
  return out;
}

// ---------------------------------------------------------------------------------------------
// JSRL-random.

TEST(Schedule, JumpStartLetsTheOracleActTheFirstHStepsOfEachEpisode) {
  CountingTask env;
  CountingOracle oracle;
  auto learner = std::make_unique<SmallLearner>(sac_config());
  ScheduleConfig sc;
  sc.roll_in = RollIn::JumpStart;
  sc.jsrl_horizon = 7;
  auto loop = std::make_unique<Loop<>>(env, oracle, *learner, training_config(), sc);
  ASSERT_TRUE(loop->ok());
  constexpr int kEpisodes = 4000;
  int h_counts[8] = {};
  std::uint64_t oracle_steps = 0;
  Loop<>::Transition t{};
  for (int e = 0; e < kEpisodes; ++e) {
    const std::uint64_t h = loop->jump_start_steps(static_cast<std::uint64_t>(e));
    ASSERT_LE(h, 7u);
    ++h_counts[h];
    for (int k = 0; k < CountingTask::kLength; ++k) {
      const bool ended = loop->act_and_step(*learner, learner->rng(), t);
      // The oracle's action exactly for the first h steps (a policy sample is never 0.5 here).
      EXPECT_EQ(t.action[0] == kOracleAction, static_cast<std::uint64_t>(k) < h)
          << "episode " << e << " step " << k;
      ASSERT_EQ(ended, k == CountingTask::kLength - 1);
      if (e < 20) loop->learn(t);  // a few episodes of learning: the policy moves
    }
    EXPECT_EQ(loop->last_episode().oracle_steps, static_cast<int>(h));
    oracle_steps += h;
  }
  // Roll-in steps are decisions that executed the oracle's action.
  EXPECT_EQ(learner->stats().oracle_decisions, oracle_steps);
  EXPECT_EQ(learner->stats().decisions, static_cast<std::uint64_t>(kEpisodes) * 10u);
  // h ~ U{0..7}: chi-square with 7 degrees of freedom, 0.999 quantile 24.3.
  double x = 0;
  const double expected = kEpisodes / 8.0;
  for (int c : h_counts) x += (c - expected) * (c - expected) / expected;
  EXPECT_LT(x, 24.3);
  // The oracle is reset every episode and stepped every step, whoever acts.
  EXPECT_EQ(oracle.resets, kEpisodes);
  EXPECT_EQ(oracle.steps, kEpisodes * CountingTask::kLength);
}

TEST(Schedule, JumpStartHorizonZeroIsTheTasksStepLimit) {
  CountingTask env;
  CountingOracle oracle;
  auto learner = std::make_unique<SmallLearner>(sac_config());
  ScheduleConfig sc;
  sc.roll_in = RollIn::JumpStart;
  auto loop = std::make_unique<Loop<>>(env, oracle, *learner, training_config(), sc);
  EXPECT_TRUE(loop->ok());
  EXPECT_EQ(loop->schedule().jsrl_horizon, CountingTask::kLength);
  // A task with no step limit needs H given.
  UnlimitedTask unlimited;
  using U = ccge::rl::TrainingLoop<UnlimitedTask, CountingOracle, SmallLearner, 100>;
  auto u = std::make_unique<U>(unlimited, oracle, *learner, training_config(), sc);
  EXPECT_FALSE(u->ok());
  sc.jsrl_horizon = 3;
  auto given = std::make_unique<U>(unlimited, oracle, *learner, training_config(), sc);
  EXPECT_TRUE(given->ok());
}

// A loop given the default schedule is the loop given none, bit for bit; and JSRL's roll-in
// lengths are a function of the environment seed and the episode index alone (drawn from no
// stream: the same whenever asked).
TEST(Schedule, TheDefaultScheduleIsThePlainLoop) {
  CountingTask env_a, env_b;
  CountingOracle oracle_a, oracle_b;
  auto a = std::make_unique<SmallLearner>(sac_config());
  auto b = std::make_unique<SmallLearner>(sac_config());
  auto plain = std::make_unique<Loop<>>(env_a, oracle_a, *a, training_config());
  auto scheduled =
      std::make_unique<Loop<>>(env_b, oracle_b, *b, training_config(), ScheduleConfig{});
  for (int i = 0; i < 300; ++i) {
    plain->step();
    scheduled->step();
  }
  EXPECT_EQ(learner_state(*a), learner_state(*b));
  EXPECT_GT(a->stats().updates, 200u);
  EXPECT_EQ(a->stats().oracle_decisions, 0u);

  ScheduleConfig sc;
  sc.roll_in = RollIn::JumpStart;
  sc.jsrl_horizon = 50;
  auto fresh = std::make_unique<Loop<>>(env_a, oracle_a, *a, training_config(), sc);
  auto ran = std::make_unique<Loop<>>(env_b, oracle_b, *b, training_config(), sc);
  for (int i = 0; i < 100; ++i) ran->step();
  TrainingConfig other = training_config();
  other.env_seed = 12345;
  auto reseeded = std::make_unique<Loop<>>(env_a, oracle_a, *a, other, sc);
  int differ = 0;
  for (std::uint64_t e = 0; e < 20; ++e) {
    EXPECT_EQ(fresh->jump_start_steps(e), ran->jump_start_steps(e));
    differ += fresh->jump_start_steps(e) != reseeded->jump_start_steps(e) ? 1 : 0;
  }
  EXPECT_GT(differ, 10);
}

// ---------------------------------------------------------------------------------------------
// AWAC's demonstrations and pre-training.

TEST(Schedule, DemonstrationsThenPretrainingThenOnlineLearning) {
  CountingTask env;
  CountingOracle oracle;
  auto learner = std::make_unique<SmallLearner>(sac_config(ccge::rl::ActorLoss::Awac));
  ScheduleConfig sc;
  sc.roll_in = RollIn::Demonstrations;
  sc.awac_demonstrations = 50;
  sc.awac_pretrain_epochs = 3;
  auto loop = std::make_unique<Loop<>>(env, oracle, *learner, training_config(), sc);
  EXPECT_EQ(loop->pretraining_updates(), 37u);  // floor(3 * 50 / 4)
  Loop<>::Transition t{};
  for (int step = 1; step <= 49; ++step) {
    loop->act_and_step(*learner, learner->rng(), t);
    EXPECT_EQ(t.action[0], kOracleAction) << "step " << step;
    EXPECT_FALSE(t.last_demonstration);
    loop->learn(t);
    EXPECT_EQ(learner->stats().updates, 0u) << "step " << step;  // past learning_starts: none
  }
  loop->act_and_step(*learner, learner->rng(), t);
  EXPECT_EQ(t.action[0], kOracleAction);
  EXPECT_TRUE(t.last_demonstration);
  loop->learn(t);
  EXPECT_EQ(learner->stats().updates, 37u + 1u);  // the pre-training, then the step's update
  EXPECT_EQ(loop->replay().size(), 50);
  for (int step = 51; step <= 60; ++step) {
    loop->act_and_step(*learner, learner->rng(), t);
    EXPECT_NE(t.action[0], kOracleAction) << "step " << step;
    EXPECT_FALSE(t.last_demonstration);
    loop->learn(t);
  }
  EXPECT_EQ(learner->stats().updates, 37u + 11u);
  EXPECT_EQ(learner->stats().oracle_decisions, 50u);
  EXPECT_EQ(learner->stats().decisions, 60u);
  EXPECT_EQ(learner->stats().rejected_actor_steps, 0u);
}

// A checkpoint at an episode boundary (before the demonstrations end, or after) resumed in a
// fresh process equals the uninterrupted run, JSRL and AWAC alike, with a reservoir store.
template <int Capacity>
void check_resume(const ScheduleConfig& sc, ccge::rl::ActorLoss loss, int split) {
  constexpr int kTotal = 160;
  CountingTask env_a, env_b;
  CountingOracle oracle_a, oracle_b;
  auto a = std::make_unique<SmallLearner>(sac_config(loss));
  auto loop_a = std::make_unique<Loop<Capacity>>(env_a, oracle_a, *a, training_config(), sc);
  for (int i = 0; i < split; ++i) loop_a->step();
  ASSERT_FALSE(loop_a->in_episode());
  std::vector<std::uint8_t> learner_blob(SmallLearner::kStateBytes);
  std::vector<std::uint8_t> loop_blob(Loop<Capacity>::state_bytes(true));
  ASSERT_EQ(a->save(learner_blob.data(), learner_blob.size()), learner_blob.size());
  ASSERT_EQ(loop_a->save(loop_blob.data(), loop_blob.size(), true), loop_blob.size());
  for (int i = split; i < kTotal; ++i) loop_a->step();

  LearnerConfig other = sac_config(loss);
  other.seed = 99;
  TrainingConfig other_training = training_config();
  other_training.env_seed = 98;
  other_training.sample_seed = 97;
  auto b = std::make_unique<SmallLearner>(other);
  auto loop_b = std::make_unique<Loop<Capacity>>(env_b, oracle_b, *b, other_training, sc);
  ASSERT_EQ(b->load(learner_blob.data(), learner_blob.size()), SmallLearner::LoadError::Ok);
  ASSERT_TRUE(loop_b->load(loop_blob.data(), loop_blob.size()));
  for (int i = split; i < kTotal; ++i) loop_b->step();
  EXPECT_EQ(learner_state(*a), learner_state(*b)) << "split at " << split;
  EXPECT_EQ(loop_a->replay().policy(), loop_b->replay().policy());
  EXPECT_EQ(a->stats().oracle_decisions, b->stats().oracle_decisions);
}

TEST(Schedule, ResumeEqualsUninterruptedRun) {
  ScheduleConfig awac;
  awac.roll_in = RollIn::Demonstrations;
  awac.awac_demonstrations = 55;
  awac.awac_pretrain_epochs = 2;
  awac.replay = ccge::rl::ReplayPolicy::Reservoir;
  check_resume<40>(awac, ccge::rl::ActorLoss::Awac, 30);  // before the demonstrations end
  check_resume<40>(awac, ccge::rl::ActorLoss::Awac, 70);  // after
  ScheduleConfig jsrl;
  jsrl.roll_in = RollIn::JumpStart;
  jsrl.jsrl_horizon = 6;
  jsrl.replay = ccge::rl::ReplayPolicy::Reservoir;
  check_resume<40>(jsrl, ccge::rl::ActorLoss::Sac, 50);
}

TEST(Schedule, ReservoirStoreInTheLoop) {
  CountingTask env;
  CountingOracle oracle;
  auto learner = std::make_unique<SmallLearner>(sac_config());
  ScheduleConfig sc;
  sc.replay = ccge::rl::ReplayPolicy::Reservoir;
  auto loop = std::make_unique<Loop<32>>(env, oracle, *learner, training_config(), sc);
  EXPECT_EQ(loop->replay().policy(), ccge::rl::ReplayPolicy::Reservoir);
  for (int i = 0; i < 500; ++i) loop->step();
  EXPECT_EQ(loop->replay().size(), 32);
  EXPECT_EQ(loop->replay().inserted(), 500u);
  // A reservoir keeps early episodes' transitions (time index and start differ by episode).
  int early = 0;
  for (int slot = 0; slot < 32; ++slot) {
    const float start = loop->replay().observation_at(slot)[0];
    for (int e = 0; e < 25; ++e)  // the first half of the run's 50 episodes
      early += start == static_cast<float>(
                            ccge::rl::episode_seed(11, static_cast<std::uint64_t>(e)) % 1000) /
                            1000.0f
                   ? 1
                   : 0;
  }
  EXPECT_GT(early, 4);
}

// ---------------------------------------------------------------------------------------------
// The bootstrapped oracle.

TEST(BootstrappedOracle, ActsAsTheBaseUntilAPolicyIsAdopted) {
  using Policy = ccge::rl::DeterministicPolicy<float, 2, 1, 8>;
  CountingOracle base;
  auto policy = std::make_unique<Policy>();
  policy->net().params().set_zero();
  policy->net().bias<2>()(0) = 0.3f;  // mean 0.3: the policy's action is tanh(0.3)
  ccge::rl::BootstrappedOracle<CountingOracle, Policy> oracle(base, *policy);
  const float obs[2] = {0.2f, 0.4f};
  oracle.reset();
  EXPECT_EQ(oracle.step(obs)[0], kOracleAction);
  EXPECT_FALSE(oracle.adopted());
  oracle.adopt();
  EXPECT_TRUE(oracle.adopted());
  EXPECT_FLOAT_EQ(oracle.step(obs)[0], std::tanh(0.3f));
  oracle.reset();
  EXPECT_FLOAT_EQ(oracle.step(obs)[0], std::tanh(0.3f));
  // The base is reset and stepped throughout (its state is that of an uninterrupted run).
  EXPECT_EQ(base.resets, 2);
  EXPECT_EQ(base.steps, 3);
}

}  // namespace
