// The replay store (core/include/ccge/rl/replay.hpp): the ring's order, uniform sampling over
// held entries, the flags, refusal of non-finite transitions; the reservoir policy's uniform
// inclusion (a chi-square bound on many seeded runs), its filling and its checkpoint.
#include "ccge/rl/replay.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>
#include <vector>

#include "ccge/bytes.hpp"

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

namespace {

// ---------------------------------------------------------------------------------------------
// Reservoir: every transition inserted is held with probability capacity / inserted.

using Reservoir = ccge::rl::ReplayBuffer<float, 3, 2, 20>;

void insert_all(Reservoir& s, int n) {
  for (int k = 0; k < n; ++k) {
    const float v = static_cast<float>(k);
    ASSERT_TRUE(s.insert({v, v, v}, {v, -v}, {-v, v}, v, {v, v, v}, false, false));
  }
}

// The upper q-quantile of chi-square with k degrees of freedom by Wilson and Hilferty's cube
// approximation (within 0.1% at k = 99): k (1 - 2/(9k) + z sqrt(2/(9k)))^3.
double chi_square_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  const double t = 1.0 - c + z * std::sqrt(c);
  return k * t * t * t;
}

// R runs of n = 100 insertions into a store of C = 20, each run with its own seed. Under the
// property, item i's count over the runs is Binomial(R, p), p = C / n, and one run's
// indicators are those of a uniform C-subset: Cov(I_i, I_j) = -p (1 - p) / (n - 1). The count
// vector then has covariance R p (1 - p) n / (n - 1) (I - 1 1^T / n), a projection of rank
// n - 1, so X = (n - 1) / n * sum_i (O_i - R p)^2 / (R p (1 - p)) is chi-square with n - 1
// degrees of freedom (R = 20000: the normal approximation of each count is close). The bound
// is its 0.999 quantile (z = 3.09): a correct store fails it for one seed in a thousand; this
// test's seeds pass (X ~ 101). A draw off by one (j uniform in [0, n - 1] instead of [0, n],
// which favours late transitions) gives X ~ 290; a ring (the newest 20 only) X ~ 400000.
TEST(Replay, ReservoirHoldsEachTransitionWithProbabilityCapacityOverInserted) {
  constexpr int kC = 20, kN = 100, kRuns = 20000;
  auto s = std::make_unique<Reservoir>();
  std::vector<int> counts(kN, 0);
  for (int r = 0; r < kRuns; ++r) {
    s->clear();
    s->set_policy(ccge::rl::ReplayPolicy::Reservoir, 0x1234ULL + static_cast<std::uint64_t>(r));
    insert_all(*s, kN);
    ASSERT_EQ(s->size(), kC);
    std::set<int> held;
    for (int slot = 0; slot < kC; ++slot) held.insert(static_cast<int>(s->observation_at(slot)[0]));
    ASSERT_EQ(held.size(), static_cast<std::size_t>(kC));  // C distinct transitions
    for (int n : held) ++counts[static_cast<std::size_t>(n)];
  }
  const double p = static_cast<double>(kC) / kN;
  const double expected = kRuns * p;
  double x = 0;
  for (int c : counts) x += (c - expected) * (c - expected);
  x *= (kN - 1.0) / kN / (kRuns * p * (1.0 - p));
  const double bound = chi_square_quantile(kN - 1, 3.09);
  std::printf("reservoir inclusion: chi-square %.1f, 0.999 bound %.1f (%d degrees of freedom)\n", x,
              bound, kN - 1);
  EXPECT_LT(x, bound);
  // The first and the last transitions are as likely as the middle ones.
  EXPECT_NEAR(counts[0], expected, 5 * std::sqrt(kRuns * p * (1 - p)));
  EXPECT_NEAR(counts[kN - 1], expected, 5 * std::sqrt(kRuns * p * (1 - p)));
}

TEST(Replay, ReservoirFillsAsTheRingThenKeepsItsSize) {
  auto ring = std::make_unique<Reservoir>();
  auto res = std::make_unique<Reservoir>();
  res->set_policy(ccge::rl::ReplayPolicy::Reservoir, 99);
  EXPECT_EQ(res->policy(), ccge::rl::ReplayPolicy::Reservoir);
  insert_all(*ring, 20);
  insert_all(*res, 20);
  for (int slot = 0; slot < 20; ++slot)
    EXPECT_EQ(ring->observation_at(slot)[0], res->observation_at(slot)[0]);
  res->clear();
  insert_all(*res, 1000);
  EXPECT_EQ(res->size(), 20);
  EXPECT_EQ(res->inserted(), 1000u);
  // Held: a sample spread over the whole history, not the newest 20 (980..999).
  int old = 0;
  for (int slot = 0; slot < 20; ++slot) old += res->observation_at(slot)[0] < 980.0f ? 1 : 0;
  EXPECT_GT(old, 10);
  // Non-finite transitions are refused as by the ring, and do not count as inserted.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(res->insert({nan, 0, 0}, {0, 0}, {0, 0}, 0, {0, 0, 0}, false, false));
  EXPECT_EQ(res->inserted(), 1000u);
  EXPECT_EQ(res->rejected(), 1u);
}

// The store's state is the ring's (the reservoir's draw is a function of the seed and the
// count): saved half-way and loaded into another store set to the same policy and seed, it
// continues exactly as the uninterrupted one.
TEST(Replay, ReservoirSaveAndLoadContinuesIdentically) {
  auto a = std::make_unique<Reservoir>();
  a->set_policy(ccge::rl::ReplayPolicy::Reservoir, 7);
  insert_all(*a, 150);
  std::vector<std::uint8_t> blob(Reservoir::kStateBytes);
  ccge::ByteWriter w(blob.data(), blob.size());
  a->save(w);
  ASSERT_FALSE(w.overflow());
  auto b = std::make_unique<Reservoir>();
  ccge::ByteReader r(blob.data(), blob.size());
  ASSERT_TRUE(b->load(r));
  b->set_policy(ccge::rl::ReplayPolicy::Reservoir, 7);
  for (int k = 150; k < 400; ++k) {
    const float v = static_cast<float>(k);
    a->insert({v, v, v}, {v, -v}, {-v, v}, v, {v, v, v}, false, k % 7 == 0);
    b->insert({v, v, v}, {v, -v}, {-v, v}, v, {v, v, v}, false, k % 7 == 0);
  }
  std::vector<std::uint8_t> sa(Reservoir::kStateBytes), sb(Reservoir::kStateBytes);
  ccge::ByteWriter wa(sa.data(), sa.size()), wb(sb.data(), sb.size());
  a->save(wa);
  b->save(wb);
  EXPECT_EQ(sa, sb);
  EXPECT_EQ(b->inserted(), 400u);
}

// The held set for a fixed seed, as platform/cortex-m/tests/fw_replay.cpp checks it on the
// target (kReservoirSum there): the draws are integer arithmetic, the same on every target.
TEST(Replay, ReservoirHeldSetIsTheFirmwaresForTheSameSeed) {
  using Fw = ccge::rl::ReplayBuffer<float, 20, 4, 64>;
  auto s = std::make_unique<Fw>();
  s->set_policy(ccge::rl::ReplayPolicy::Reservoir, 5);
  Fw::Observation o{};
  Fw::Action a{};
  for (int n = 0; n < 1000; ++n) {
    o[0] = static_cast<float>(n);
    ASSERT_TRUE(s->insert(o, a, a, 0.5f, o, false, false));
  }
  std::uint32_t sum = 0;
  for (int slot = 0; slot < 64; ++slot)
    sum += static_cast<std::uint32_t>(s->observation_at(slot)[0]);
  EXPECT_EQ(sum, 31948u);
}

TEST(Replay, ReservoirDrawIsUniformInItsRange) {
  // reservoir_draw(seed, n) is in [0, n]; over many seeds each value comes up alike.
  constexpr int kN = 9, kSeeds = 90000;
  int counts[kN + 1] = {};
  for (int seed = 0; seed < kSeeds; ++seed) {
    const std::uint64_t j = ccge::rl::reservoir_draw(static_cast<std::uint64_t>(seed), kN);
    ASSERT_LE(j, static_cast<std::uint64_t>(kN));
    ++counts[j];
  }
  for (int c : counts) EXPECT_NEAR(c, kSeeds / (kN + 1), 5 * std::sqrt(kSeeds / (kN + 1.0)));
}

}  // namespace
