// Fork-join over a few independent pieces of work: the learner's per-critic work within one
// update (each critic's target, forward, backward and optimizer step touch only that critic's
// network, workspace and gradient).
//
//   ForkJoin                 the interface: run(n, task, context) calls task(context, i) for
//                            every i in [0, n), possibly on several threads, and returns once
//                            all n calls have returned
//   fork_join(fj, n, f)      f(i) for i in [0, n) through fj, or in order on the calling
//                            thread when fj is null
//
// The core has no threads: the host implements ForkJoin over a second thread
// (ccge_host/fork_join_thread.hpp), a dual-core MCU could over its second core. Each index's
// work is the same sequence of operations whichever thread runs it, and results are combined
// in index order after the join, so a learner's results are the same bit for bit with or
// without one. Nothing here allocates.
#pragma once

namespace ccge::runtime {

class ForkJoin {
 public:
  using Task = void (*)(void* context, int index) noexcept;
  virtual void run(int n, Task task, void* context) noexcept = 0;

 protected:
  ForkJoin() = default;
  ForkJoin(const ForkJoin&) = default;
  ForkJoin& operator=(const ForkJoin&) = default;
  ~ForkJoin() = default;
};

template <typename F>
void fork_join(ForkJoin* fj, int n, F& f) noexcept {
  if (fj == nullptr || n < 2) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  fj->run(
      n, [](void* context, int index) noexcept { (*static_cast<F*>(context))(index); }, &f);
}

}  // namespace ccge::runtime
