#include "ccge_host/fork_join_thread.hpp"

#include <chrono>
#include <thread>

#if defined(__SSE__)
#include <immintrin.h>
#endif

namespace ccge::host {
namespace {

void relax() noexcept {
#if defined(__SSE__)
  _mm_pause();
#endif
}

unsigned current_fp_control() noexcept {
#if defined(__SSE__)
  return _mm_getcsr();
#else
  return 0;
#endif
}

void set_fp_control(unsigned control) noexcept {
#if defined(__SSE__)
  _mm_setcsr(control);
#else
  (void)control;
#endif
}

// How long a waiting side spins before it sleeps: longer than the gaps between the fork-joins
// of one update (the actor's serial part, well under a millisecond at the sizes ccge trains),
// short enough that an idle helper gives its core back quickly.
constexpr auto kSpin = std::chrono::microseconds(2000);

// Waits until `value` differs from `seen` (acquire); returns the new value. Counts sleeps.
std::uint32_t wait_for_change(const std::atomic<std::uint32_t>& value, std::uint32_t seen,
                              std::atomic<std::uint64_t>* sleeps) noexcept {
  const auto start = std::chrono::steady_clock::now();
  for (int spins = 0;; ++spins) {
    const std::uint32_t v = value.load(std::memory_order_acquire);
    if (v != seen) return v;
    if ((spins & 63) == 63) {
      if (std::chrono::steady_clock::now() - start > kSpin) break;
      std::this_thread::yield();  // a thread waiting for this core (more threads than cores) runs
    }
    relax();
  }
  for (;;) {
    if (sleeps != nullptr) sleeps->fetch_add(1, std::memory_order_relaxed);
    value.wait(seen, std::memory_order_acquire);
    const std::uint32_t v = value.load(std::memory_order_acquire);
    if (v != seen) return v;
  }
}

}  // namespace

ForkJoinThread::ForkJoinThread() {
  const unsigned fp_control = current_fp_control();
  thread_ = std::thread([this, fp_control] { helper_main(fp_control); });
}

ForkJoinThread::~ForkJoinThread() {
  stop_.store(true, std::memory_order_release);
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
  thread_.join();
}

void ForkJoinThread::run(int n, Task task, void* context) noexcept {
  if (n <= 0) return;
  if (n == 1) {
    task(context, 0);
    return;
  }
  task_ = task;
  context_ = context;
  n_ = n;
  const std::uint32_t generation = posted_.fetch_add(1, std::memory_order_release) + 1;
  posted_.notify_one();
  for (int i = 0; i < n; i += 2) task(context, i);
  std::uint32_t done = done_.load(std::memory_order_acquire);
  while (done != generation) done = wait_for_change(done_, done, nullptr);
}

void ForkJoinThread::helper_main(unsigned fp_control) noexcept {
  set_fp_control(fp_control);
  std::uint32_t seen = 0;
  for (;;) {
    seen = wait_for_change(posted_, seen, &sleeps_);
    if (stop_.load(std::memory_order_acquire)) return;
    for (int i = 1; i < n_; i += 2) task_(context_, i);
    done_.store(seen, std::memory_order_release);
    done_.notify_one();
  }
}

}  // namespace ccge::host
