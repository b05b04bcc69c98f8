// The control side's runtime operations allocate nothing: pushing transitions into the SPSC
// queue (including when it is full and drops), polling the parameter snapshot (nothing new,
// a pick-up, a refused corrupt publication), and the learner side's pops and publications;
// and two-core training as a whole (both threads: steps, hand-overs, pick-ups, updates,
// publications, pause and resume); and learner updates that share their critics' work with the
// fork-join helper thread.
// Separate binary: it links counting_allocator.cpp, which replaces the global allocator.
#include <gtest/gtest.h>

#include <array>
#include <memory>

#include "ccge/rl/training.hpp"
#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
#include "ccge_host/fork_join_thread.hpp"
#include "ccge_host/two_core_training.hpp"
#include "ccge_sim/pendulum.hpp"
#include "counting_allocator.hpp"

namespace {

using ccge::runtime::PollStatus;
using ccge::test::CountAllocations;

struct Transition {
  std::array<float, 20> obs, next_obs;
  std::array<float, 4> action, oracle_action;
  float reward;
  bool terminated, truncated;
};

TEST(RuntimeNoAlloc, QueueAndSnapshotOperationsDoNotAllocate) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  // Construction (allowed to allocate) before counting starts.
  auto queue = std::make_unique<ccge::runtime::SpscQueue<Transition, 64> >();
  auto snap = std::make_unique<ccge::runtime::Snapshot<5000> >();
  auto params = std::make_unique<std::array<float, 5000> >();
  auto source = std::make_unique<std::array<float, 5000> >();
  long allocations = 0;
  int updated = 0, corrupt = 0, delivered = 0;
  {
    CountAllocations counter;
    Transition t{};
    for (int step = 0; step < 1000; ++step) {
      // Control side: the step boundary, then the transition (the queue fills: drops).
      const auto r = snap->poll_into(params->data());
      updated += r.status == PollStatus::Updated ? 1 : 0;
      corrupt += r.status == PollStatus::Corrupt ? 1 : 0;
      t.reward = static_cast<float>(step);
      queue->try_push(t);
      (void)queue->size_approx();
      // Learner side, every 100 steps: drain and publish.
      if (step % 100 == 99) {
        Transition out{};
        while (queue->try_pop(out)) ++delivered;
        (*source)[0] = static_cast<float>(step);
        snap->publish(static_cast<std::uint64_t>(step), 0, source->data());
        if (step == 499) snap->slot_data_for_testing(0)[1] += 1.0f;  // one refused pick-up
        if (step == 499) snap->slot_data_for_testing(1)[1] += 1.0f;
        if (step == 499) snap->slot_data_for_testing(2)[1] += 1.0f;
      }
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(updated, 8);  // 10 publications, one refused as corrupt, the last not yet polled
  EXPECT_EQ(corrupt, 1);
  EXPECT_EQ(delivered + static_cast<int>(queue->drops()), 1000);
#endif
}

TEST(RuntimeNoAlloc, TwoCoreTrainingDoesNotAllocate) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  using Learner = ccge::rl::Learner<float, 3, 1, 16, 16>;
  using Loop = ccge::rl::TrainingLoop<ccge::sim::Pendulum, ccge::rl::NoOracle<1>, Learner, 2048>;
  using Runtime = ccge::host::TwoCoreTraining<Loop, 256>;
  ccge::rl::LearnerConfig c;
  c.oracle = ccge::rl::OracleUse::Off;
  ccge::rl::TrainingConfig t;
  t.learning_starts = 200;
  t.random_steps = 20;
  ccge::sim::Pendulum env;
  ccge::rl::NoOracle<1> oracle;
  auto learner = std::make_unique<Learner>(c);
  auto loop = std::make_unique<Loop>(env, oracle, *learner, t);
  auto policy = std::make_unique<Learner>(*learner);
  for (const auto work : {ccge::host::LearnerWork::Locked, ccge::host::LearnerWork::Free}) {
    ccge::host::TwoCoreOptions o;
    o.work = work;
    o.learner_core = -1;
    auto runtime = std::make_unique<Runtime>(*loop, *learner, *policy, o);
    runtime->start();  // creating the thread allocates; counting starts after
    long allocations = 0;
    {
      CountAllocations counter;
      for (int i = 0; i < 800; ++i) runtime->step();
      runtime->pause();
      runtime->resume();
      for (int i = 0; i < 200; ++i) runtime->step();
      runtime->pause();
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0) << ccge::host::learner_work_name(work);
    EXPECT_GT(runtime->stats().updates, 0u);
    runtime->stop();
  }
#endif
}

TEST(RuntimeNoAlloc, LearnerUpdatesOnTwoThreadsDoNotAllocate) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  using Learner = ccge::rl::Learner<float, 23, 4, 32, 32>;
  ccge::rl::LearnerConfig c;
  c.oracle = ccge::rl::OracleUse::Both;
  auto learner = std::make_unique<Learner>(c);
  auto sample = std::make_unique<Learner::Sample>();
  sample->observation.setConstant(0.1f);
  sample->next_observation.setConstant(0.2f);
  sample->action.setConstant(0.3f);
  sample->oracle_action.setConstant(-0.3f);
  sample->reward.setConstant(1.0f);
  sample->terminated.setZero();
  sample->truncated.setZero();
  ccge::host::ForkJoinThread fj;  // starting the helper allocates; counting starts after
  learner->set_fork_join(&fj);
  long allocations = 0;
  {
    CountAllocations counter;
    for (int u = 0; u < 50; ++u) learner->update(*sample);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(learner->stats().critic_steps, 50u);
#endif
}

}  // namespace
