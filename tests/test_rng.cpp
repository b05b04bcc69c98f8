#include "ccge/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

namespace {

TEST(Rng, SameSeedSameStream) {
  ccge::Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const std::uint32_t x = a.next_u32();
    EXPECT_EQ(x, b.next_u32());
    differs |= x != c.next_u32();
  }
  EXPECT_TRUE(differs);
}

// Pins the stream: xoshiro128++ seeded through splitmix64. Any change to the generator
// changes every reproducible run, so it must show up here. The firmware test checks the
// same values on Cortex-M.
TEST(Rng, KnownStream) {
  ccge::Rng rng(1);
  const std::uint32_t first = rng.next_u32();
  ccge::Rng again(1);
  EXPECT_EQ(first, again.next_u32());
  // splitmix64(1 + golden) first output, split in two 32-bit words, then one xoshiro128++ step.
  std::uint64_t z = 1 + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  const auto s0 = static_cast<std::uint32_t>(z);
  std::uint64_t z2 = 1 + 2 * 0x9e3779b97f4a7c15ULL;
  z2 = (z2 ^ (z2 >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z2 = (z2 ^ (z2 >> 27)) * 0x94d049bb133111ebULL;
  z2 ^= z2 >> 31;
  const auto s3 = static_cast<std::uint32_t>(z2 >> 32);
  const std::uint32_t sum = s0 + s3;
  EXPECT_EQ(first, ((sum << 7) | (sum >> 25)) + s0);
}

TEST(Rng, UniformMomentsAndRange) {
  ccge::Rng rng(7);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const float u = rng.uniform();
    ASSERT_GE(u, 0.0f);
    ASSERT_LT(u, 1.0f);
    sum += u;
    sum2 += double(u) * u;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 0.005);  // sd of the mean ~0.00065
  EXPECT_NEAR(var, 1.0 / 12.0, 0.002);
}

TEST(Rng, BelowIsUniformOverSmallRange) {
  ccge::Rng rng(9);
  int counts[7] = {};
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const std::uint32_t k = rng.below(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 7, 400);  // sd ~ 92
}

TEST(Rng, NormalMoments) {
  ccge::Rng rng(11);
  const int n = 200000;
  double sum = 0, sum2 = 0, sum4 = 0;
  int beyond2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    ASSERT_TRUE(std::isfinite(x));
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
    beyond2 += std::abs(x) > 2.0;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.015);
  EXPECT_NEAR(sum4 / n, 3.0, 0.1);                  // kurtosis of a normal
  EXPECT_NEAR(double(beyond2) / n, 0.0455, 0.003);  // P(|x| > 2)
}

TEST(Rng, StateRoundTripContinuesExactly) {
  ccge::Rng rng(5);
  for (int i = 0; i < 3; ++i) rng.normal();  // leaves a spare normal pending
  const ccge::Rng::State saved = rng.state();
  float expected[10];
  for (float& e : expected) e = rng.normal();
  ccge::Rng other(999);
  other.set_state(saved);
  for (float e : expected) EXPECT_EQ(e, other.normal());
}

// fill_normal is a faster way to make the same draws: the same bits, the same state after,
// for every length (odd ones leave a spare) and with or without a spare pending before.
TEST(Rng, FillNormalMatchesSuccessiveNormalCalls) {
  float got[600], want[600];
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    for (int pending = 0; pending <= 1; ++pending) {
      for (int n : {0, 1, 2, 3, 5, 15, 16, 17, 31, 32, 33, 63, 64, 127, 256, 511, 512, 600}) {
        ccge::Rng batch(seed), single(seed);
        for (int i = 0; i < pending; ++i) {
          batch.normal();
          single.normal();
        }
        batch.fill_normal(got, n);
        for (int i = 0; i < n; ++i) want[i] = single.normal();
        for (int i = 0; i < n; ++i)
          ASSERT_EQ(std::memcmp(&got[i], &want[i], sizeof(float)), 0)
              << "seed " << seed << " pending " << pending << " n " << n << " i " << i;
        const ccge::Rng::State a = batch.state(), b = single.state();
        ASSERT_EQ(std::memcmp(a.s, b.s, sizeof a.s), 0) << "seed " << seed << " n " << n;
        ASSERT_EQ(a.has_spare, b.has_spare) << "seed " << seed << " n " << n;
        if (a.has_spare) {
          ASSERT_EQ(a.spare_normal, b.spare_normal);
        }
        for (int i = 0; i < 5; ++i) ASSERT_EQ(batch.normal(), single.normal());
        ASSERT_EQ(batch.next_u32(), single.next_u32());
      }
    }
  }
}

TEST(PortableLog, BranchFreeCoreMatchesTheCheckedLog) {
  ccge::Rng rng(4);
  for (int i = 0; i < 100000; ++i) {
    const float x = i % 2 ? std::exp(rng.uniform(-80.0f, 80.0f)) : rng.uniform() + 0x1.0p-46f;
    const float a = ccge::detail::portable_log(x), b = ccge::detail::portable_log_normal(x);
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "x = " << x;
  }
}

TEST(PortableLog, MatchesStdLogWithinTwoUlp) {
  ccge::Rng rng(3);
  for (int i = 0; i < 100000; ++i) {
    // Log-uniform over [1e-30, 1e30] plus the RNG's own range (0, 1).
    const float x = i % 2 ? std::exp(rng.uniform(-69.0f, 69.0f)) : rng.uniform() + 1e-7f;
    const float got = ccge::detail::portable_log(x);
    const double want = std::log(static_cast<double>(x));
    const double ulp = std::nextafter(std::abs(static_cast<float>(want)), INFINITY) -
                       std::abs(static_cast<float>(want));
    ASSERT_LE(std::abs(got - want), 2.0 * ulp + 1e-12) << "x = " << x;
  }
  EXPECT_EQ(ccge::detail::portable_log(1.0f), 0.0f);
  EXPECT_TRUE(std::isnan(ccge::detail::portable_log(-1.0f)));
  EXPECT_TRUE(std::isinf(ccge::detail::portable_log(0.0f)));
}

}  // namespace
