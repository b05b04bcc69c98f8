// The two-core training runtime (ccge_host/two_core_training.hpp), label "runtime": runs under
// ThreadSanitizer in CI. Small SAC learners on Pendulum, so that the instrumented build stays
// fast; the learning comparison at full size is in test_learning.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "ccge/rl/training.hpp"
#include "ccge_host/runtime.hpp"
#include "ccge_host/two_core_training.hpp"
#include "ccge_sim/pendulum.hpp"

namespace {

using ccge::host::LearnerWork;
using ccge::host::TwoCoreOptions;
using Learner = ccge::rl::Learner<float, 3, 1, 16, 16>;
using Loop = ccge::rl::TrainingLoop<ccge::sim::Pendulum, ccge::rl::NoOracle<1>, Learner, 4096>;

ccge::rl::LearnerConfig sac_config() {
  ccge::rl::LearnerConfig c;
  c.oracle = ccge::rl::OracleUse::Off;
  c.seed = 3;
  return c;
}

ccge::rl::TrainingConfig training(int learning_starts, int updates_per_step = 1) {
  ccge::rl::TrainingConfig t;
  t.learning_starts = learning_starts;
  t.updates_per_step = updates_per_step;
  t.random_steps = 50;
  return t;
}

// Everything one run needs, allocated once.
template <std::size_t QueueCapacity = 1024>
struct Rig {
  ccge::sim::Pendulum env;
  ccge::rl::NoOracle<1> oracle;
  std::unique_ptr<Learner> learner = std::make_unique<Learner>(sac_config());
  std::unique_ptr<Loop> loop;
  std::unique_ptr<Learner> policy;
  std::unique_ptr<ccge::host::TwoCoreTraining<Loop, QueueCapacity>> runtime;

  Rig(const ccge::rl::TrainingConfig& t, const TwoCoreOptions& o) {
    loop = std::make_unique<Loop>(env, oracle, *learner, t);
    policy = std::make_unique<Learner>(*learner);
    runtime = std::make_unique<ccge::host::TwoCoreTraining<Loop, QueueCapacity>>(*loop, *learner,
                                                                                 *policy, o);
  }
};

std::vector<float> rollout_parameters(const Learner& l) {
  std::vector<float> p(Learner::kRolloutParams);
  l.export_rollout_parameters(p.data());
  return p;
}

TwoCoreOptions unpinned(LearnerWork work, int max_lead = 8) {
  TwoCoreOptions o;
  o.work = work;
  o.max_lead = max_lead;
  o.learner_core = -1;  // ctest may run other tests on the same cores
  return o;
}

}  // namespace

TEST(TwoCoreTraining, RejectsBadOptions) {
  using T = ccge::host::TwoCoreTraining<Loop, 64>;
  TwoCoreOptions o;
  o.max_lead = 0;
  EXPECT_NE(T::error(o), nullptr);
  o.max_lead = 65;  // more than the queue holds: transitions would be dropped
  EXPECT_NE(T::error(o), nullptr);
  o.max_lead = 64;
  EXPECT_EQ(T::error(o), nullptr);
  o.publish_every = 0;
  EXPECT_NE(T::error(o), nullptr);
}

// Locked: the learner sees every transition and runs exactly the updates single-threaded
// training runs; the control side is never more than max_lead steps ahead; the acting copy
// ends with the learner's parameters.
TEST(TwoCoreTraining, LockedRunsTheSingleThreadedScheduleOfUpdates) {
  constexpr int kSteps = 1500, kStarts = 300, kUpdatesPerStep = 2, kLead = 4;
  Rig rig(training(kStarts, kUpdatesPerStep), unpinned(LearnerWork::Locked, kLead));
  rig.runtime->start();
  int episodes = 0;
  for (int i = 0; i < kSteps; ++i) episodes += rig.runtime->step() ? 1 : 0;
  rig.runtime->stop();
  const auto s = rig.runtime->stats();
  EXPECT_EQ(s.steps, kSteps);
  EXPECT_EQ(s.transitions, kSteps);
  EXPECT_EQ(s.queue_drops, 0u);
  EXPECT_EQ(s.corrupt, 0u);
  const std::uint64_t expected_updates = (kSteps - kStarts + 1) * kUpdatesPerStep;
  EXPECT_EQ(s.updates, expected_updates);
  EXPECT_EQ(rig.learner->stats().updates, expected_updates);
  EXPECT_EQ(rig.loop->replay().size(), kSteps);
  EXPECT_GT(s.pickups, 0u);
  EXPECT_LE(s.max_lag_steps, kLead);
  EXPECT_EQ(episodes, kSteps / 200);
  // Rollout counters were handed to the learner: every step after the warm-up acted.
  EXPECT_EQ(rig.learner->stats().decisions, static_cast<std::uint64_t>(kSteps - 50));
  // The last publication is the learner's final state; picking it up makes the copy equal.
  rig.runtime->pick_up();
  EXPECT_EQ(rollout_parameters(*rig.policy), rollout_parameters(*rig.learner));
}

// max_lead 1: every step acts with parameters that include every earlier transition's
// updates, as single-threaded training does (lag 0, age 0).
TEST(TwoCoreTraining, LeadOfOneActsWithUpToDateParameters) {
  Rig rig(training(100), unpinned(LearnerWork::Locked, 1));
  rig.runtime->start();
  for (int i = 0; i < 600; ++i) rig.runtime->step();
  rig.runtime->stop();
  const auto s = rig.runtime->stats();
  EXPECT_EQ(s.max_lag_steps, 0.0);
  EXPECT_EQ(s.max_age_updates, 0.0);
  EXPECT_EQ(s.updates, 501u);
  EXPECT_EQ(s.pickups, 500u);  // one publication per update; all but the last picked up
}

// pause(): the learner is at rest (no update happens while paused) with every transition sent
// taken in; resume() lets it go on.
TEST(TwoCoreTraining, PauseHoldsTheLearnerAtRest) {
  Rig rig(training(100), unpinned(LearnerWork::Free));
  rig.runtime->start();
  for (int i = 0; i < 400; ++i) rig.runtime->step();
  rig.runtime->pause();
  const auto a = rig.runtime->stats();
  const std::uint64_t learner_updates = rig.learner->stats().updates;
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const auto b = rig.runtime->stats();
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_EQ(learner_updates, rig.learner->stats().updates);
  EXPECT_EQ(a.transitions + a.queue_drops, 400u);
  EXPECT_EQ(static_cast<std::uint64_t>(rig.loop->replay().size()), a.transitions);
  rig.runtime->resume();
  // The free learner goes on updating on what it has.
  const auto t0 = std::chrono::steady_clock::now();
  while (rig.runtime->learner_updates() == b.updates &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_GT(rig.runtime->learner_updates(), b.updates);
  rig.runtime->stop();
}

// The control loop does not depend on the learner: with the learner thread held (paused),
// a free-running configuration keeps stepping at its pace; the queue fills and the rest is
// dropped and counted exactly. The pace (100 Hz, 10 ms periods) is loose enough for a loaded
// CI machine and the sanitizer builds; a miss would mean the control side waited.
TEST(TwoCoreTraining, ControlKeepsItsPaceWithTheLearnerHeld) {
  constexpr int kSteps = 150;
  constexpr std::size_t kQueue = 64;
  Rig<kQueue> rig(training(10), unpinned(LearnerWork::Free));
  rig.runtime->start();
  rig.runtime->pause();  // the learner thread now spins at rest and takes nothing in
  ccge::host::Pacer pacer(10'000'000);
  pacer.start();
  for (int i = 0; i < kSteps; ++i) {
    pacer.wait();
    rig.runtime->step();
  }
  const auto s = rig.runtime->stats();
  EXPECT_EQ(s.steps, kSteps);
  EXPECT_EQ(s.transitions, 0u);
  EXPECT_EQ(s.queue_drops, kSteps - kQueue);
  EXPECT_LE(pacer.misses(), 2u) << "worst lateness " << pacer.worst_lateness_ns() << " ns";
  rig.runtime->resume();
  rig.runtime->stop();
  EXPECT_EQ(rig.runtime->stats().transitions, kQueue);  // what the queue held was taken in
}
