#include "ccge/rl/replay.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

namespace {

using Store = ccge::rl::ReplayBuffer<float, 3, 2, 5>;

// Transition number n carries n in every field, so its origin is visible after sampling.
void insert_numbered(Store& s, int n, bool terminated = false, bool truncated = false) {
  const float v = static_cast<float>(n);
  ASSERT_TRUE(s.insert({v, v, v}, {v, -v}, {-v, v}, 10.0f * v, {v + 1, v + 1, v + 1}, terminated,
                       truncated));
}

TEST(Replay, WrapsAroundKeepingTheNewest) {
  auto s = std::make_unique<Store>();
  for (int n = 0; n < 3; ++n) insert_numbered(*s, n);
  EXPECT_EQ(s->size(), 3);
  EXPECT_FALSE(s->full());
  for (int n = 3; n < 12; ++n) insert_numbered(*s, n);
  EXPECT_EQ(s->size(), 5);
  EXPECT_TRUE(s->full());
  EXPECT_EQ(s->inserted(), 12u);
  // Held: 7..11, oldest first.
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(s->observation_at(s->slot_of(i))[0], static_cast<float>(7 + i));
    EXPECT_EQ(s->reward_at(s->slot_of(i)), 10.0f * static_cast<float>(7 + i));
  }
}

TEST(Replay, SamplingCoversOnlyValidEntriesUniformly) {
  auto s = std::make_unique<ccge::rl::ReplayBuffer<float, 3, 2, 100>>();
  for (int n = 0; n < 10; ++n) {
    const float v = static_cast<float>(n);
    s->insert({v, v, v}, {v, -v}, {-v, v}, v, {v, v, v}, false, false);
  }
  ccge::Rng rng(4);
  auto batch = std::make_unique<ccge::rl::ReplayBuffer<float, 3, 2, 100>::Sample<64>>();
  int counts[10] = {};
  const int rounds = 500;
  for (int r = 0; r < rounds; ++r) {
    ASSERT_TRUE(s->sample(rng, *batch));
    for (int j = 0; j < 64; ++j) {
      const int n = static_cast<int>(batch->observation(0, j));
      ASSERT_GE(n, 0);
      ASSERT_LT(n, 10);  // only the 10 valid entries
      ASSERT_EQ(batch->index[static_cast<std::size_t>(j)], n);
      ++counts[n];
    }
  }
  const double expected = rounds * 64 / 10.0;  // 3200 each, sd ~54
  for (int c : counts) EXPECT_NEAR(c, expected, 300);
}

TEST(Replay, SampleCarriesEveryFieldAndKeepsTheFlagsApart) {
  auto s = std::make_unique<Store>();
  insert_numbered(*s, 4, /*terminated=*/true, /*truncated=*/false);
  ccge::Rng rng(1);
  Store::Sample<2> b;
  ASSERT_TRUE(s->sample(rng, b));
  for (int j = 0; j < 2; ++j) {
    EXPECT_EQ(b.observation.col(j), Eigen::Vector3f(4, 4, 4));
    EXPECT_EQ(b.action.col(j), Eigen::Vector2f(4, -4));
    EXPECT_EQ(b.oracle_action.col(j), Eigen::Vector2f(-4, 4));
    EXPECT_EQ(b.reward(0, j), 40.0f);
    EXPECT_EQ(b.next_observation.col(j), Eigen::Vector3f(5, 5, 5));
    EXPECT_EQ(b.terminated(0, j), 1.0f);
    EXPECT_EQ(b.truncated(0, j), 0.0f);
  }
  s->clear();
  insert_numbered(*s, 2, false, true);
  ASSERT_TRUE(s->sample(rng, b));
  EXPECT_EQ(b.terminated(0, 0), 0.0f);
  EXPECT_EQ(b.truncated(0, 0), 1.0f);
}

TEST(Replay, EmptyStoreRefusesToSample) {
  auto s = std::make_unique<Store>();
  ccge::Rng rng(1);
  Store::Sample<4> b;
  b.reward.setConstant(7.0f);
  EXPECT_FALSE(s->sample(rng, b));
  EXPECT_EQ(b.reward(0, 0), 7.0f);
}

TEST(Replay, NonFiniteTransitionsAreRefusedAndCounted) {
  auto s = std::make_unique<Store>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(s->insert({nan, 0, 0}, {0, 0}, {0, 0}, 0, {0, 0, 0}, false, false));
  EXPECT_FALSE(s->insert({0, 0, 0}, {0, inf}, {0, 0}, 0, {0, 0, 0}, false, false));
  EXPECT_FALSE(s->insert({0, 0, 0}, {0, 0}, {nan, 0}, 0, {0, 0, 0}, false, false));
  EXPECT_FALSE(s->insert({0, 0, 0}, {0, 0}, {0, 0}, -inf, {0, 0, 0}, false, false));
  EXPECT_FALSE(s->insert({0, 0, 0}, {0, 0}, {0, 0}, 0, {0, 0, nan}, false, false));
  EXPECT_EQ(s->size(), 0);
  EXPECT_EQ(s->rejected(), 5u);
}

}  // namespace
