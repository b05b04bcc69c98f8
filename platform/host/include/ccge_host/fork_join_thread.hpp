// A second thread for the learner's fork-join (ccge/runtime/fork_join.hpp): the per-critic
// work of each update split across the calling thread and a helper.
//
//   ForkJoinThread fj;          starts the helper (the one allocation, here)
//   learner.set_fork_join(&fj); each update's per-critic work now runs on both threads
//
// run(n, task, context) hands the odd indices to the helper, runs the even ones on the calling
// thread and returns when both are done. The helper waits for work by spinning for a short
// while (the gaps inside an update are shorter than a wake-up) and then sleeping on the
// atomic (a futex on Linux), so it does not keep a core busy between updates or when the
// learner stops. It runs with the floating-point environment (MXCSR: flush-to-zero) of the
// thread that constructed it, so both halves round alike. run() is called by one thread at a
// time (the learner's). Nothing allocates after construction; the destructor stops and joins.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

#include "ccge/runtime/fork_join.hpp"

namespace ccge::host {

class ForkJoinThread final : public runtime::ForkJoin {
 public:
  ForkJoinThread();
  ~ForkJoinThread();
  ForkJoinThread(const ForkJoinThread&) = delete;
  ForkJoinThread& operator=(const ForkJoinThread&) = delete;

  void run(int n, Task task, void* context) noexcept override;

  // Times the helper went to sleep waiting for work (it spun for the rest).
  std::uint64_t sleeps() const noexcept { return sleeps_.load(std::memory_order_relaxed); }

 private:
  void helper_main(unsigned fp_control) noexcept;

  // The posted work: written by run() before the release increment of posted_.
  Task task_ = nullptr;
  void* context_ = nullptr;
  int n_ = 0;
  alignas(64) std::atomic<std::uint32_t> posted_{0};  // generation of the latest work
  alignas(64) std::atomic<std::uint32_t> done_{0};    // generation the helper finished
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> sleeps_{0};
  std::thread thread_;
};

}  // namespace ccge::host
