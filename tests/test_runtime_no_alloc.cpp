// The control side's runtime operations allocate nothing: pushing transitions into the SPSC
// queue (including when it is full and drops), polling the parameter snapshot (nothing new,
// a pick-up, a refused corrupt publication), and the learner side's pops and publications.
// Separate binary: it links counting_allocator.cpp, which replaces the global allocator.
#include <gtest/gtest.h>

#include <array>
#include <memory>

#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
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

}  // namespace
