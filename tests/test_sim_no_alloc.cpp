// The simulator allocates only at construction: after a warm-up (which lets ODE size its
// per-thread stack and contact-joint arena), physics steps with ground contacts, resets and
// task steps perform no heap allocation (counting_allocator.cpp counts every malloc, ODE's too).
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_sim/quadx.hpp"
#include "ccge_sim/quadx_tasks.hpp"
#include "counting_allocator.hpp"

namespace {

using ccge::test::CountAllocations;

TEST(SimAllocationCounter, SeesAllocations) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  {
    CountAllocations counter;
    int* volatile p = new int(3);  // volatile: the pair must not be elided
    delete p;
    EXPECT_EQ(counter.count(), 1);
  }
  // ODE's own mallocs (libode.so) are seen too: building a world allocates.
  long allocations = 0;
  {
    CountAllocations counter;
    ccge::sim::QuadX quad;
    allocations = counter.count();
  }
  EXPECT_GT(allocations, 0);
#endif
}

// Falls onto the ground, rests there, is reset, flies again: contacts come and go.
[[maybe_unused]] int fly_and_crash(ccge::sim::QuadX& quad, int cycles) {
  ccge::control::QuadXSetpoint sp;
  int landings = 0;
  for (int c = 0; c < cycles; ++c) {
    ccge::sim::QuadXStartState s;
    s.position = {0.0, 0.0, 0.3};
    s.euler = {0.3, 0.1, 0.0};
    (void)quad.reset(s);
    sp.thrust = 0.0f;
    for (int i = 0; i < 240; ++i) quad.control_step(sp);  // 2 s: lands and rests (contacts)
    landings += quad.contact_count() > 0;
    sp.thrust = 0.6f;
    sp.body_rates = {0.1f, -0.2f, 0.5f};
    for (int i = 0; i < 60; ++i) quad.control_step(sp);  // takes off again
  }
  return landings;
}

TEST(SimNoAllocation, PhysicsWithContactsAndResets) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  ccge::sim::QuadXParams p;
  p.motor_noise = 0.02;
  ccge::sim::QuadX quad(p);
  fly_and_crash(quad, 2);  // warm-up
  long allocations = 0;
  int landings = 0;
  {
    CountAllocations counter;
    landings = fly_and_crash(quad, 170);  // ~100k physics steps
    ccge::Rng rng(3);
    ccge::sim::QuadXRandomization r;
    r.position = 0.1;
    r.mass_fraction = 0.1;
    r.wind_force = 0.01;
    for (int i = 0; i < 100; ++i) (void)quad.reset(ccge::sim::QuadXStartState{}, r, rng);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_FALSE(quad.diverged());
  EXPECT_EQ(landings, 170);
#endif
}

template <typename Task, typename Oracle>
int run_episodes(Task& task, Oracle& oracle, int first_seed, int episodes) {
  int steps = 0;
  for (int e = 0; e < episodes; ++e) {
    auto obs = task.reset(static_cast<std::uint64_t>(first_seed + e));
    oracle.reset();
    for (;;) {
      auto a = oracle.step(obs.data());
      if (e % 3 == 1) a[3] = -1.0f;  // some episodes crash into the ground
      const auto r = task.step(a);
      obs = r.observation;
      ++steps;
      if (r.terminated || r.truncated) break;
    }
  }
  return steps;
}

TEST(SimNoAllocation, WaypointsEpisodes) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  ccge::sim::QuadXWaypointsConfig c;
  c.sparse_reward = false;
  c.randomization.position = 0.1;
  ccge::sim::QuadXWaypoints<2> task(c);
  ccge::control::QuadXPidOracle oracle(1.0f / 30.0f);
  run_episodes(task, oracle, 0, 3);  // warm-up
  long allocations = 0;
  int steps = 0;
  {
    CountAllocations counter;
    steps = run_episodes(task, oracle, 100, 20);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(steps, 1000);
#endif
}

TEST(SimNoAllocation, HoverEpisodes) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  ccge::sim::QuadXHover task;
  ccge::control::QuadXPidOracle oracle(1.0f / 40.0f);
  run_episodes(task, oracle, 0, 3);  // warm-up
  long allocations = 0;
  {
    CountAllocations counter;
    run_episodes(task, oracle, 100, 10);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
#endif
}

// The whole CCGE training step on QuadX-Waypoints: oracle, rollout decision (actor and both
// critics), simulator step, replay insert, replay sample and a full learner update.
TEST(SimNoAllocation, CcgeTrainingStepOnWaypoints) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  using Env = ccge::sim::QuadXWaypoints<2>;
  using L = ccge::rl::Learner<float, Env::kObservationSize, 4, 32, 32>;
  using Loop = ccge::rl::TrainingLoop<Env, ccge::control::QuadXPidOracle, L, 4096>;
  Env task;
  ccge::control::QuadXPidOracle oracle(1.0f / 30.0f);
  auto learner = std::make_unique<L>();  // start-up: the only allocations
  ccge::rl::TrainingConfig tc;
  tc.learning_starts = 100;
  auto loop = std::make_unique<Loop>(task, oracle, *learner, tc);
  for (int i = 0; i < 400; ++i) loop->step();  // warm-up, past learning_starts
  long allocations = 0;
  {
    CountAllocations counter;
    for (int i = 0; i < 1500; ++i) loop->step();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GE(learner->stats().critic_steps, 1500u);
  EXPECT_GT(learner->stats().decisions, 1500u);
  EXPECT_GE(loop->episodes(), 1u);
#endif
}

}  // namespace
