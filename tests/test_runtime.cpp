// The two-core runtime's building blocks: the SPSC transition queue and the parameter
// snapshot, single-threaded for their contracts and under concurrent stress for their claims
// (order, contents, exact drop counts, no torn or out-of-order snapshots). ctest label
// "runtime"; the tsan preset runs these under ThreadSanitizer.
#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
#include "sanitizers.hpp"

namespace {

using ccge::runtime::PollStatus;
using ccge::runtime::Snapshot;
using ccge::runtime::SpscQueue;

#if defined(CCGE_TEST_TSAN) || defined(CCGE_TEST_ASAN)
constexpr bool kSanitized = true;  // instrumented memory accesses: scale the stress down
#else
constexpr bool kSanitized = false;
#endif

// An item whose every field is derived from its sequence number.
struct Item {
  std::uint64_t seq;
  std::uint32_t a, b, c;
  float f;
};
constexpr std::uint32_t mix32(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  return static_cast<std::uint32_t>(x);
}
Item make_item(std::uint64_t seq) {
  return {seq, mix32(seq), mix32(seq + 1) ^ 0xA5A5A5A5u, static_cast<std::uint32_t>(seq * 3u),
          static_cast<float>(seq & 0xFFFFFFu)};
}
bool item_ok(const Item& it) {
  const Item e = make_item(it.seq);
  return it.a == e.a && it.b == e.b && it.c == e.c && it.f == e.f;
}

// Spin politely: the test machine may have fewer free cores than threads.
void relax() { std::this_thread::yield(); }

// ---------------------------------------------------------------------------------------------
// SpscQueue, single-threaded.

TEST(SpscQueue, FifoFullDropsAndEmpty) {
  SpscQueue<Item, 8> q;
  EXPECT_EQ(q.capacity(), 8u);
  EXPECT_TRUE(q.empty_approx());
  Item out{};
  EXPECT_FALSE(q.try_pop(out));
  for (std::uint64_t s = 0; s < 8; ++s) EXPECT_TRUE(q.try_push(make_item(s)));
  EXPECT_TRUE(q.full_approx());
  EXPECT_EQ(q.size_approx(), 8u);
  EXPECT_FALSE(q.try_push(make_item(8)));
  EXPECT_FALSE(q.try_push(make_item(9)));
  EXPECT_EQ(q.drops(), 2u);
  for (std::uint64_t s = 0; s < 8; ++s) {
    ASSERT_TRUE(q.try_pop(out));
    EXPECT_EQ(out.seq, s);
    EXPECT_TRUE(item_ok(out));
  }
  EXPECT_FALSE(q.try_pop(out));
  EXPECT_EQ(q.pushed(), 8u);
  EXPECT_EQ(q.popped(), 8u);
  // Space again after popping.
  EXPECT_TRUE(q.try_push(make_item(10)));
  ASSERT_TRUE(q.try_pop(out));
  EXPECT_EQ(out.seq, 10u);
}

TEST(SpscQueue, IndicesWrapAround) {
  // Start 5 below 2^32: the free-running indices overflow within the first items.
  SpscQueue<Item, 4> q(0xFFFFFFFBu);
  std::uint64_t next_push = 0, next_pop = 0;
  Item out{};
  for (int round = 0; round < 50; ++round) {
    const int n = 1 + round % 4;
    for (int k = 0; k < n; ++k) ASSERT_TRUE(q.try_push(make_item(next_push++)));
    EXPECT_EQ(q.size_approx(), static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      ASSERT_TRUE(q.try_pop(out));
      ASSERT_EQ(out.seq, next_pop++);
      ASSERT_TRUE(item_ok(out));
    }
    EXPECT_TRUE(q.empty_approx());
  }
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(q.try_push(make_item(next_push++)));
  EXPECT_FALSE(q.try_push(make_item(999)));
  EXPECT_EQ(q.drops(), 1u);
  EXPECT_EQ(q.pushed(), static_cast<std::uint32_t>(next_push));
}

TEST(SpscQueue, ConsumeHandsOutInOrderUpToMax) {
  SpscQueue<Item, 16> q;
  for (std::uint64_t s = 0; s < 10; ++s) ASSERT_TRUE(q.try_push(make_item(s)));
  std::vector<std::uint64_t> seen;
  EXPECT_EQ(q.consume([&](const Item& it) { seen.push_back(it.seq); }, 4), 4u);
  EXPECT_EQ(q.size_approx(), 6u);
  EXPECT_EQ(q.consume([&](const Item& it) { seen.push_back(it.seq); }), 6u);
  EXPECT_EQ(q.consume([&](const Item& it) { seen.push_back(it.seq); }), 0u);
  ASSERT_EQ(seen.size(), 10u);
  for (std::uint64_t s = 0; s < 10; ++s) EXPECT_EQ(seen[s], s);
}

// ---------------------------------------------------------------------------------------------
// SpscQueue, two threads.

constexpr std::uint64_t kQueueItems = kSanitized ? (1u << 21) : (1u << 22);

// The producer retries until each push succeeds: every item arrives, in order, intact.
TEST(SpscQueue, ConcurrentLosslessOrderAndContents) {
  auto q = std::make_unique<SpscQueue<Item, 1024>>();
  std::thread producer([&] {
    for (std::uint64_t s = 0; s < kQueueItems; ++s) {
      const Item it = make_item(s);
      while (!q->try_push(it)) relax();
    }
  });
  std::uint64_t expected = 0, bad = 0;
  Item out{};
  while (expected < kQueueItems) {
    if (!q->try_pop(out)) {
      relax();
      continue;
    }
    if (out.seq != expected || !item_ok(out)) ++bad;
    expected = out.seq + 1;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_FALSE(q->try_pop(out));
  // Every failed try_push counted as a drop, even though the producer then retried it.
  EXPECT_EQ(q->pushed(), static_cast<std::uint32_t>(kQueueItems));
}

// The producer never retries (the control side's behaviour): what arrives is in order and
// intact, and drops == pushed attempts - popped exactly. The producer offers bursts of twice
// the capacity, then lets the consumer catch up, so that both drops and deliveries are many.
TEST(SpscQueue, ConcurrentDropsAreCountedExactly) {
  constexpr std::size_t kCap = 256;
  auto q = std::make_unique<SpscQueue<Item, kCap>>();
  std::atomic<bool> start{false}, done{false};
  std::uint64_t producer_drops = 0;
  std::thread producer([&] {
    while (!start.load(std::memory_order_acquire)) relax();
    for (std::uint64_t s = 0; s < kQueueItems; ++s) {
      if (!q->try_push(make_item(s))) ++producer_drops;
      if (s % (2 * kCap) == 2 * kCap - 1)
        while (q->size_approx() > kCap / 4) relax();  // test pacing only
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t popped = 0, bad = 0, last = 0;
  bool first = true;
  Item out{};
  const auto check = [&] {
    if ((!first && out.seq <= last) || !item_ok(out)) ++bad;
    first = false;
    last = out.seq;
    ++popped;
  };
  start.store(true, std::memory_order_release);
  for (;;) {
    if (q->try_pop(out)) {
      check();
    } else if (done.load(std::memory_order_acquire)) {
      while (q->try_pop(out)) check();  // drain what the finished producer left
      break;
    } else {
      relax();
    }
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(popped, kQueueItems / 8);
  EXPECT_EQ(popped + producer_drops, kQueueItems);
  EXPECT_EQ(q->drops(), static_cast<std::uint32_t>(kQueueItems - popped));
  EXPECT_EQ(q->pushed(), static_cast<std::uint32_t>(popped));
  std::printf("  %llu items offered, %llu delivered, %u dropped\n",
              static_cast<unsigned long long>(kQueueItems), static_cast<unsigned long long>(popped),
              q->drops());
}

// Batched draining (the learner side's pattern) against a never-waiting producer.
TEST(SpscQueue, ConcurrentConsumeBatches) {
  auto q = std::make_unique<SpscQueue<Item, 512>>();
  constexpr std::uint64_t kItems = kQueueItems / 2;
  std::thread producer([&] {
    for (std::uint64_t s = 0; s < kItems; ++s) {
      const Item it = make_item(s);
      while (!q->try_push(it)) relax();
    }
  });
  std::uint64_t expected = 0, bad = 0;
  while (expected < kItems) {
    const std::size_t n = q->consume(
        [&](const Item& it) {
          if (it.seq != expected || !item_ok(it)) ++bad;
          expected = it.seq + 1;
        },
        64);
    if (n == 0) relax();
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
}

// ---------------------------------------------------------------------------------------------
// Snapshot, single-threaded.

// Float i of version v: exactly representable, different for neighbouring versions.
float value(std::uint64_t v, std::size_t i) {
  return static_cast<float>((v * 2654435761u + i * 40503u) & 0xFFFFFFu);
}
template <std::size_t N>
void fill_version(float* dst, std::uint64_t v) {
  for (std::size_t i = 0; i < N; ++i) dst[i] = value(v, i);
}
template <std::size_t N>
bool all_from_version(const float* x, std::uint64_t v) {
  for (std::size_t i = 0; i < N; ++i)
    if (x[i] != value(v, i)) return false;
  return true;
}

template <typename Check>
class SnapshotContract : public ::testing::Test {};
using Checks = ::testing::Types<ccge::runtime::WordChecksum, ccge::runtime::Crc32Checksum>;
TYPED_TEST_SUITE(SnapshotContract, Checks);

TYPED_TEST(SnapshotContract, NothingBeforeTheFirstPublication) {
  auto snap = std::make_unique<Snapshot<37, TypeParam>>();
  float dst[37] = {};
  const auto r = snap->poll_into(dst);
  EXPECT_EQ(r.status, PollStatus::Unchanged);
  EXPECT_EQ(r.version, 0u);
  EXPECT_EQ(dst[0], 0.0f);
}

TYPED_TEST(SnapshotContract, PicksUpTheNewestOnce) {
  constexpr std::size_t N = 37;  // not a multiple of the checksum's lanes
  auto snap = std::make_unique<Snapshot<N, TypeParam>>();
  float src[N], dst[N] = {};
  for (std::uint64_t v = 1; v <= 3; ++v) {
    fill_version<N>(src, v);
    snap->publish(v, 100 * v, src);
  }
  EXPECT_EQ(snap->latest_version_hint(), 3u);
  auto r = snap->poll_into(dst);
  EXPECT_EQ(r.status, PollStatus::Updated);
  EXPECT_EQ(r.version, 3u);
  EXPECT_EQ(r.stamp, 300u);
  EXPECT_TRUE(all_from_version<N>(dst, 3));
  r = snap->poll_into(dst);
  EXPECT_EQ(r.status, PollStatus::Unchanged);
  EXPECT_EQ(r.version, 3u);
  // The fill form, and the next version after a pick-up.
  snap->publish(4, 400, [](float* d) { fill_version<N>(d, 4); });
  r = snap->poll_into(dst);
  EXPECT_EQ(r.status, PollStatus::Updated);
  EXPECT_EQ(r.version, 4u);
  EXPECT_TRUE(all_from_version<N>(dst, 4));
  EXPECT_EQ(snap->reader_stats().updates, 2u);
  EXPECT_EQ(snap->reader_stats().polls, 3u);
}

TYPED_TEST(SnapshotContract, CorruptPublicationIsRefusedAndThePreviousKept) {
  constexpr std::size_t N = 64;
  auto snap = std::make_unique<Snapshot<N, TypeParam>>();
  float dst[N] = {};
  snap->publish(1, 0, [](float* d) { fill_version<N>(d, 1); });
  ASSERT_EQ(snap->poll_into(dst).status, PollStatus::Updated);
  snap->publish(2, 0, [](float* d) { fill_version<N>(d, 2); });
  for (int slot = 0; slot < 3; ++slot) snap->slot_data_for_testing(slot)[17] += 1.0f;
  const auto r = snap->poll_into(dst);
  EXPECT_EQ(r.status, PollStatus::Corrupt);
  EXPECT_EQ(r.version, 1u);
  EXPECT_TRUE(all_from_version<N>(dst, 1));
  EXPECT_EQ(snap->reader_stats().corrupt, 1u);
  // The next good publication goes through.
  snap->publish(3, 0, [](float* d) { fill_version<N>(d, 3); });
  EXPECT_EQ(snap->poll_into(dst).status, PollStatus::Updated);
  EXPECT_TRUE(all_from_version<N>(dst, 3));
}

TYPED_TEST(SnapshotContract, VersionThatDoesNotIncreaseIsRefused) {
  constexpr std::size_t N = 8;
  auto snap = std::make_unique<Snapshot<N, TypeParam>>();
  float dst[N] = {};
  snap->publish(5, 0, [](float* d) { fill_version<N>(d, 5); });
  ASSERT_EQ(snap->poll_into(dst).status, PollStatus::Updated);
  snap->publish(5, 0, [](float* d) { fill_version<N>(d, 6); });
  EXPECT_EQ(snap->poll_into(dst).status, PollStatus::NotNewer);
  EXPECT_TRUE(all_from_version<N>(dst, 5));
  EXPECT_EQ(snap->reader_stats().not_newer, 1u);
}

TEST(Snapshot, ChecksumsSeeOneChangedBitAndTheVersion) {
  float x[100];
  fill_version<100>(x, 7);
  for (int which = 0; which < 2; ++which) {
    auto f =
        which == 0 ? &ccge::runtime::WordChecksum::compute : &ccge::runtime::Crc32Checksum::compute;
    const std::uint32_t c = f(x, 100, 7);
    EXPECT_NE(f(x, 100, 8), c);
    for (int i = 0; i < 100; i += 7) {
      float y[100];
      std::memcpy(y, x, sizeof x);
      y[i] = std::bit_cast<float>(std::bit_cast<std::uint32_t>(y[i]) ^ (1u << (i % 32)));
      EXPECT_NE(f(y, 100, 7), c) << i;
    }
    // Two words swapped.
    float z[100];
    std::memcpy(z, x, sizeof x);
    std::swap(z[3], z[60]);
    EXPECT_NE(f(z, 100, 7), c);
  }
}

// ---------------------------------------------------------------------------------------------
// Snapshot, two threads: a writer publishing thousands of versions of a few thousand floats,
// a reader polling as fast as it can. Every pick-up must be one whole version (all floats from
// it, checksum good) and versions must increase.

template <typename Check>
void snapshot_stress(std::uint64_t versions) {
  constexpr std::size_t N = 4099;
  auto snap = std::make_unique<Snapshot<N, Check>>();
  std::atomic<std::uint64_t> reader_at{0};
  std::thread writer([&] {
    for (std::uint64_t v = 1; v <= versions; ++v) {
      snap->publish(v, v * 10, [v](float* d) { fill_version<N>(d, v); });
      // Test pacing only (the real writer never waits): stay within a few versions of the
      // reader, so that pick-ups overlap publications often even on a loaded machine.
      while (v >= reader_at.load(std::memory_order_relaxed) + 8) relax();
    }
  });
  std::vector<float> dst(N, -1.0f);
  std::uint64_t last = 0, torn = 0, refused = 0, bad_stamp = 0, updates = 0, idle = 0;
  while (last < versions) {
    const auto r = snap->poll_into(dst.data());
    if (r.status == PollStatus::Updated) {
      ++updates;
      if (r.version <= last) ++refused;
      if (!all_from_version<N>(dst.data(), r.version)) ++torn;
      if (r.stamp != r.version * 10) ++bad_stamp;
      last = r.version;
      reader_at.store(last, std::memory_order_relaxed);
    } else if (r.status != PollStatus::Unchanged) {
      ++refused;
    } else if (++idle % 256 == 0) {
      relax();
    }
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(refused, 0u);
  EXPECT_EQ(bad_stamp, 0u);
  EXPECT_EQ(snap->reader_stats().corrupt, 0u);
  EXPECT_EQ(snap->reader_stats().not_newer, 0u);
  EXPECT_GE(updates, 1u);
  std::printf("  %llu versions published, %llu picked up\n",
              static_cast<unsigned long long>(versions), static_cast<unsigned long long>(updates));
}

TEST(Snapshot, ConcurrentPickUpsAreWholeAndMonotonic) {
  snapshot_stress<ccge::runtime::WordChecksum>(kSanitized ? 5000 : 20000);
}
TEST(Snapshot, ConcurrentPickUpsAreWholeAndMonotonicCrc32) {
  snapshot_stress<ccge::runtime::Crc32Checksum>(kSanitized ? 1000 : 5000);
}

// ---------------------------------------------------------------------------------------------
// Both together in the runtime's pattern: a "control" thread that, every step, picks up
// parameters at the step boundary, "acts" with them (a sum over some of them) and pushes a
// transition recording the version it acted with and the action; a "learner" thread that
// drains transitions, checks each action against the version it claims, and publishes a new
// version after each batch. Checks both directions at once.

constexpr std::size_t kProbe = 64;
template <std::size_t N>
float act_with(const float* params) {
  float a = 0.0f;
  for (std::size_t i = 0; i < kProbe && i < N; ++i) a += params[i];
  return a;
}

TEST(Runtime, ControlAndLearnerThreadsExchangeWithoutLocks) {
  constexpr std::size_t N = 1024;
  struct Transition {
    std::uint64_t step;
    std::uint64_t params_version;
    float action;
  };
  auto queue = std::make_unique<SpscQueue<Transition, 256>>();
  auto snap = std::make_unique<Snapshot<N>>();
  const std::uint64_t steps = kSanitized ? 200000 : 2000000;
  std::atomic<bool> started{false}, control_done{false};
  std::atomic<std::uint64_t> published_count{0};  // for the control loop's stopping rule
  std::uint64_t learner_bad = 0, received = 0, published = 0;

  std::thread learner([&] {
    std::vector<float> expected_params(N);
    std::uint64_t last_step = 0;
    bool first = true;
    started.store(true, std::memory_order_release);
    for (;;) {
      const bool done = control_done.load(std::memory_order_acquire);
      const std::size_t n = queue->consume([&](const Transition& t) {
        bool ok = first || t.step > last_step;
        if (t.params_version > published) ok = false;
        if (t.params_version != 0) {
          fill_version<N>(expected_params.data(), t.params_version);
          ok = ok && t.action == act_with<N>(expected_params.data());
        } else {
          ok = ok && t.action == 0.0f;
        }
        learner_bad += ok ? 0 : 1;
        first = false;
        last_step = t.step;
        ++received;
      });
      if (n != 0) {
        ++published;
        snap->publish(published, 0, [&](float* d) { fill_version<N>(d, published); });
        published_count.store(published, std::memory_order_relaxed);
      } else if (done) {
        break;
      } else {
        relax();
      }
    }
  });

  while (!started.load(std::memory_order_acquire)) relax();
  std::vector<float> params(N, 0.0f);
  std::uint64_t version = 0, control_bad = 0;
  // At least `steps` steps, and on until the learner has published 200 versions (a loaded
  // machine may give the learner's thread little time).
  std::uint64_t s = 0;
  for (; s < steps || published_count.load(std::memory_order_relaxed) < 200; ++s) {
    const auto r = snap->poll_into(params.data());  // step boundary
    if (r.status == PollStatus::Updated) {
      if (r.version <= version || !all_from_version<N>(params.data(), r.version)) ++control_bad;
      version = r.version;
    } else if (r.status != PollStatus::Unchanged) {
      ++control_bad;
    }
    queue->try_push({s, version, act_with<N>(params.data())});
    if (s % 4096 == 4095) std::this_thread::yield();  // share a loaded machine's cores
  }
  control_done.store(true, std::memory_order_release);
  learner.join();
  EXPECT_EQ(control_bad, 0u);
  EXPECT_EQ(learner_bad, 0u);
  EXPECT_EQ(received + queue->drops(), s);
  EXPECT_GE(published, 200u);
  std::printf("  %llu steps, %llu transitions delivered, %u dropped, %llu versions published\n",
              static_cast<unsigned long long>(s), static_cast<unsigned long long>(received),
              queue->drops(), static_cast<unsigned long long>(published));
}

}  // namespace
