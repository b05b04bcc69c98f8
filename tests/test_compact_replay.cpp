// CompactReplay (ccge/rl/compact_replay.hpp) against two independent references: the full
// ReplayBuffer (the same draws give the same batches until the compact store drops a
// transition) and a plain list of every transition inserted (what the compact store holds is
// always the newest of them, field for field, whatever the episode lengths).
#include "ccge/rl/compact_replay.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <memory>

#include "ccge/rl/replay.hpp"

namespace {

constexpr int kObs = 5;
constexpr int kAct = 2;

struct T {
  std::array<float, kObs> s, s2;
  std::array<float, kAct> a, ao;
  float r;
  bool term, trunc;
};

// Episodes of random lengths: s_{t+1} = s'_t inside an episode, a fresh s at each start.
class EpisodeStream {
 public:
  EpisodeStream(std::uint64_t seed, int max_len) : rng_(seed), max_len_(max_len) {}
  T next() {
    if (left_ == 0) {
      for (float& x : s_) x = rng_.uniform(-1.0f, 1.0f);
      left_ = 1 + static_cast<int>(rng_.below(static_cast<std::uint32_t>(max_len_)));
    }
    T t;
    t.s = s_;
    for (float& x : t.s2) x = rng_.uniform(-1.0f, 1.0f);
    for (float& x : t.a) x = rng_.uniform(-1.0f, 1.0f);
    for (float& x : t.ao) x = rng_.uniform(-1.0f, 1.0f);
    t.r = rng_.uniform(-5.0f, 5.0f);
    --left_;
    t.term = left_ == 0 && rng_.below(2) == 0;
    t.trunc = left_ == 0 && !t.term;
    s_ = t.s2;
    return t;
  }

 private:
  ccge::Rng rng_;
  int max_len_;
  int left_ = 0;
  std::array<float, kObs> s_{};
};

template <typename Store>
bool insert(Store& store, const T& t) {
  return store.insert(t.s, t.a, t.ao, t.r, t.s2, t.term, t.trunc);
}

bool same(const std::array<float, kObs>& a, const std::array<float, kObs>& b) {
  return std::memcmp(a.data(), b.data(), sizeof a) == 0;
}

template <typename Store>
void expect_holds_newest(const Store& store, const std::deque<T>& all) {
  const int n = store.size();
  ASSERT_LE(static_cast<std::size_t>(n), all.size());
  for (int i = 0; i < n; ++i) {
    const T& want = all[all.size() - static_cast<std::size_t>(n) + static_cast<std::size_t>(i)];
    const auto got = store.at(i);
    ASSERT_TRUE(same(got.observation, want.s)) << i;
    ASSERT_TRUE(same(got.next_observation, want.s2)) << i;
    ASSERT_EQ(got.action, want.a) << i;
    ASSERT_EQ(got.oracle_action, want.ao) << i;
    ASSERT_EQ(got.reward, want.r) << i;
    ASSERT_EQ(got.terminated, want.term) << i;
    ASSERT_EQ(got.truncated, want.trunc) << i;
  }
}

TEST(CompactReplay, HoldsTheNewestTransitionsExactlyAcrossEpisodeBreaks) {
  for (int max_len : {1, 2, 7, 50}) {
    auto store = std::make_unique<ccge::rl::CompactReplay<float, kObs, kAct, 64>>();
    EpisodeStream stream(static_cast<std::uint64_t>(max_len), max_len);
    std::deque<T> all;
    for (int k = 0; k < 1000; ++k) {
      all.push_back(stream.next());
      ASSERT_TRUE(insert(*store, all.back()));
      expect_holds_newest(*store, all);
      // Slots: one per transition, one per chain break, one for the newest s'.
      ASSERT_LE(store->size(), 63);
      ASSERT_LE(store->slots_used(), 64);
    }
    EXPECT_EQ(store->inserted(), 1000u);
    if (max_len == 1) {
      EXPECT_EQ(store->shared_observations(), 0u);
      EXPECT_EQ(store->size(), 32);  // every transition breaks the chain
    }
    if (max_len == 50) {
      EXPECT_GT(store->shared_observations(), 900u);
      EXPECT_GE(store->size(), 50);  // long episodes: nearly a transition per slot
    }
  }
}

TEST(CompactReplay, DrawsTheSameBatchesAsTheFullStoreUntilItDropsOne) {
  constexpr int kCap = 300;
  auto compact = std::make_unique<ccge::rl::CompactReplay<float, kObs, kAct, kCap>>();
  auto full = std::make_unique<ccge::rl::ReplayBuffer<float, kObs, kAct, kCap>>();
  using Sample = ccge::rl::ReplaySample<float, kObs, kAct, 16>;
  auto a = std::make_unique<Sample>();
  auto b = std::make_unique<Sample>();
  EpisodeStream stream(3, 40);
  ccge::Rng ra(77), rb(77);
  int compared = 0;
  for (int k = 0; k < 250; ++k) {
    const T t = stream.next();
    insert(*compact, t);
    insert(*full, t);
    ASSERT_EQ(compact->size(), full->size());  // nothing dropped yet (250 + breaks < 300)
    ASSERT_TRUE(compact->sample(ra, *a));
    ASSERT_TRUE(full->sample(rb, *b));
    ASSERT_EQ(a->observation, b->observation);
    ASSERT_EQ(a->next_observation, b->next_observation);
    ASSERT_EQ(a->action, b->action);
    ASSERT_EQ(a->oracle_action, b->oracle_action);
    ASSERT_EQ(a->reward, b->reward);
    ASSERT_EQ(a->terminated, b->terminated);
    ASSERT_EQ(a->truncated, b->truncated);
    ++compared;
  }
  EXPECT_EQ(compared, 250);
  EXPECT_EQ(ra.below(1000), rb.below(1000));  // the same number of draws
}

TEST(CompactReplay, SamplesUniformlyOverWhatItHolds) {
  auto store = std::make_unique<ccge::rl::CompactReplay<float, kObs, kAct, 40>>();
  EpisodeStream stream(5, 6);
  std::deque<T> all;
  for (int k = 0; k < 500; ++k) {
    all.push_back(stream.next());
    insert(*store, all.back());
  }
  const int n = store->size();
  auto batch = std::make_unique<ccge::rl::ReplaySample<float, kObs, kAct, 64>>();
  ccge::Rng rng(9);
  std::vector<int> counts(static_cast<std::size_t>(n), 0);
  const int rounds = 1000;
  for (int r = 0; r < rounds; ++r) {
    ASSERT_TRUE(store->sample(rng, *batch));
    for (int j = 0; j < 64; ++j) {
      // Identify the sample by its reward among the held transitions.
      int found = -1;
      for (int i = 0; i < n; ++i)
        if (store->at(i).reward == batch->reward(0, j)) found = i;
      ASSERT_GE(found, 0);
      const auto t = store->at(found);
      for (int i = 0; i < kObs; ++i) {
        ASSERT_EQ(batch->observation(i, j), t.observation[static_cast<std::size_t>(i)]);
        ASSERT_EQ(batch->next_observation(i, j), t.next_observation[static_cast<std::size_t>(i)]);
      }
      ++counts[static_cast<std::size_t>(found)];
    }
  }
  const double expected = rounds * 64.0 / n;
  for (int c : counts) EXPECT_NEAR(c, expected, 5.0 * std::sqrt(expected));
}

TEST(CompactReplay, RefusesNonFiniteTransitionsAndSharesOnlyIdenticalBits) {
  auto store = std::make_unique<ccge::rl::CompactReplay<float, kObs, kAct, 16>>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::array<float, kObs> s{1, 2, 3, 4, 5}, s2{2, 3, 4, 5, 6};
  const std::array<float, kAct> a{0.5f, -0.5f};
  EXPECT_FALSE(store->insert(s, {nan, 0}, a, 1.0f, s2, false, false));
  EXPECT_FALSE(store->insert(s, a, a, std::numeric_limits<float>::infinity(), s2, false, false));
  EXPECT_FALSE(store->insert(s, a, a, 1.0f, {nan, 0, 0, 0, 0}, false, false));
  EXPECT_EQ(store->rejected(), 3u);
  EXPECT_EQ(store->size(), 0);
  EXPECT_EQ(store->slots_used(), 0);
  ccge::Rng rng(1);
  auto batch = std::make_unique<ccge::rl::ReplaySample<float, kObs, kAct, 4>>();
  EXPECT_FALSE(store->sample(rng, *batch));
  ASSERT_TRUE(store->insert(s, a, a, 1.0f, s2, false, false));
  EXPECT_EQ(store->slots_used(), 2);
  // -0.0 and 0.0 compare equal but are different bits: stored apart, so both come back exact.
  std::array<float, kObs> z{0, 0, 0, 0, 0}, nz{-0.0f, 0, 0, 0, 0};
  ASSERT_TRUE(store->insert(s2, a, a, 2.0f, z, false, false));  // shares s2
  ASSERT_TRUE(store->insert(nz, a, a, 3.0f, s, true, false));   // does not share z
  EXPECT_EQ(store->shared_observations(), 1u);
  EXPECT_EQ(store->slots_used(), 5);
  EXPECT_TRUE(std::signbit(store->at(2).observation[0]));
  EXPECT_FALSE(std::signbit(store->at(1).next_observation[0]));
}

}  // namespace
