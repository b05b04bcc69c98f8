// The learner's fork-join (ccge/runtime/fork_join.hpp) and its host thread
// (ccge_host/fork_join_thread.hpp): every index runs once, the odd ones on the helper, the
// helper sleeps when idle and wakes for the next run, it rounds as its creator does, and a
// learner's updates through it are the same bit for bit as on one thread. Label "runtime": the
// tsan preset runs these under ThreadSanitizer.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <thread>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "ccge/rng.hpp"
#include "ccge/runtime/fork_join.hpp"
#include "ccge_host/fork_join_thread.hpp"

#if defined(__SSE__)
#include <immintrin.h>
#endif

namespace {

using ccge::host::ForkJoinThread;

struct Marks {
  std::array<std::atomic<int>, 16> calls{};
  std::array<std::atomic<bool>, 16> on_helper{};
  std::thread::id caller;
};

void mark(void* context, int index) noexcept {
  auto* m = static_cast<Marks*>(context);
  m->calls[static_cast<std::size_t>(index)].fetch_add(1, std::memory_order_relaxed);
  m->on_helper[static_cast<std::size_t>(index)].store(std::this_thread::get_id() != m->caller,
                                                      std::memory_order_relaxed);
}

TEST(ForkJoinThread, RunsEveryIndexOnceTheOddOnesOnTheHelper) {
  ForkJoinThread fj;
  for (int round = 0; round < 200; ++round) {
    for (int n = 0; n <= 9; ++n) {
      Marks m;
      m.caller = std::this_thread::get_id();
      fj.run(n, &mark, &m);
      for (int i = 0; i < 16; ++i) {
        const auto k = static_cast<std::size_t>(i);
        ASSERT_EQ(m.calls[k].load(), i < n ? 1 : 0) << "n " << n << " index " << i;
        if (i < n && n > 1) {
          ASSERT_EQ(m.on_helper[k].load(), i % 2 == 1) << "n " << n;
        }
      }
    }
  }
}

TEST(ForkJoinThread, ForkJoinWithoutOneRunsInOrderOnTheCaller) {
  std::vector<int> order;
  auto f = [&](int i) noexcept { order.push_back(i); };
  ccge::runtime::fork_join(nullptr, 5, f);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(ForkJoinThread, AnIdleHelperSleepsAndWakesForTheNextRun) {
  ForkJoinThread fj;
  Marks m;
  m.caller = std::this_thread::get_id();
  fj.run(2, &mark, &m);
  // Longer than the helper spins: it goes to sleep on the atomic.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_GE(fj.sleeps(), 1u);
  fj.run(2, &mark, &m);
  EXPECT_EQ(m.calls[1].load(), 2);
  EXPECT_TRUE(m.on_helper[1].load());
}

#if defined(__SSE__)
void tiny_product(void* context, int index) noexcept {
  auto* out = static_cast<float*>(context);
  volatile float a = 1e-20f, b = 1e-20f;  // the product, 1e-40, is subnormal
  out[index] = a * b;
}

TEST(ForkJoinThread, TheHelperRoundsAsItsCreator) {
  const unsigned saved = _mm_getcsr();
  for (const bool flush : {true, false}) {
    _mm_setcsr(flush ? (saved | 0x8040u) : (saved & ~0x8040u));
    float out[2] = {-1.0f, -1.0f};
    {
      ForkJoinThread fj;  // takes this thread's MXCSR
      fj.run(2, &tiny_product, out);
    }
    EXPECT_EQ(out[0], flush ? 0.0f : 1e-40f);
    EXPECT_EQ(std::memcmp(&out[0], &out[1], sizeof(float)), 0) << "flush " << flush;
  }
  _mm_setcsr(saved);
}
#endif

// A learner's update through the helper thread against the same updates on one thread.
constexpr int kObs = 23, kAct = 4, kHidden = 32, kBatch = 64;
using L = ccge::rl::Learner<float, kObs, kAct, kHidden, kBatch>;

void random_sample(ccge::Rng& rng, L::Sample& s) {
  for (int j = 0; j < kBatch; ++j) {
    for (int i = 0; i < kObs; ++i) {
      s.observation(i, j) = rng.uniform(-1.0f, 1.0f);
      s.next_observation(i, j) = rng.uniform(-1.0f, 1.0f);
    }
    for (int i = 0; i < kAct; ++i) {
      s.action(i, j) = rng.uniform(-0.95f, 0.95f);
      s.oracle_action(i, j) = rng.uniform(-0.95f, 0.95f);
    }
    s.reward(0, j) = rng.uniform(-1.0f, 1.0f);
    s.terminated(0, j) = rng.uniform() < 0.1f ? 1.0f : 0.0f;
    s.truncated(0, j) = 0.0f;
  }
}

void expect_same_updates(const ccge::rl::LearnerConfig& config, const char* what) {
  auto serial = std::make_unique<L>(config);
  auto threaded = std::make_unique<L>(config);
  ForkJoinThread fj;
  threaded->set_fork_join(&fj);
  auto sample = std::make_unique<L::Sample>();
  ccge::Rng rng(7);
  for (int u = 0; u < 30; ++u) {
    random_sample(rng, *sample);
    serial->update(*sample);
    threaded->update(*sample);
  }
  EXPECT_EQ(serial->stats().critic_steps, 30u) << what;
  EXPECT_EQ(serial->stats().actor_steps, 30u) << what;
  std::vector<std::uint8_t> a(L::kStateBytes), b(L::kStateBytes);
  ASSERT_EQ(serial->save(a.data(), a.size()), L::kStateBytes);
  ASSERT_EQ(threaded->save(b.data(), b.size()), L::kStateBytes);
  EXPECT_TRUE(a == b) << what << ": the learner states differ";
  // and the state moved: the updates did something
  auto fresh = std::make_unique<L>(config);
  std::vector<std::uint8_t> c(L::kStateBytes);
  ASSERT_EQ(fresh->save(c.data(), c.size()), L::kStateBytes);
  EXPECT_FALSE(a == c) << what;
}

TEST(LearnerForkJoin, UpdatesAreTheSameBitForBitOnTwoThreads) {
  ccge::rl::LearnerConfig c;
  c.oracle = ccge::rl::OracleUse::Both;
  c.uncertainty = ccge::rl::Uncertainty::Explicit;
  c.lambda = 0.03f;
  expect_same_updates(c, "CCGE explicit");
  c.uncertainty = ccge::rl::Uncertainty::Implicit;
  expect_same_updates(c, "CCGE implicit");
  c.oracle = ccge::rl::OracleUse::Off;
  expect_same_updates(c, "SAC");
  c.actor_loss = ccge::rl::ActorLoss::Awac;
  expect_same_updates(c, "AWAC");
}

}  // namespace
