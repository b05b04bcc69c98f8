#include "ccge/optim/adam.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ccge/nn/mlp.hpp"
#include "ccge/optim/vector_ops.hpp"

namespace {

using ccge::optim::Adam;
using ccge::optim::AdamConfig;
using ccge::optim::StepStatus;

// Expected values worked out independently (Python, the textbook/PyTorch update rules) for
// p0 = 1, gradients 0.5, -1, 0.25, lr 0.1, betas (0.9, 0.999), eps 1e-8.
template <bool Ams = false>
void expect_trajectory(const AdamConfig& config, const double (&grads)[3],
                       const double (&expected)[3]) {
  Adam<double, 16, Ams> opt(config);
  alignas(64) double p[16] = {1.0};
  for (int t = 0; t < 3; ++t) {
    alignas(64) double g[16] = {grads[t]};
    ASSERT_EQ(opt.step(p, g), StepStatus::Applied);
    EXPECT_NEAR(p[0], expected[t], 1e-8) << "step " << t + 1;
    EXPECT_EQ(p[1], 0.0);  // zero gradient, zero weight: untouched
  }
}

TEST(Adam, HandComputedSteps) {
  expect_trajectory(AdamConfig::adam(0.1f), {0.5, -1.0, 0.25},
                    {0.900000002, 0.936610354, 0.95027942});
}

TEST(Adam, CoupledL2WeightDecay) {
  expect_trajectory(AdamConfig::adam(0.1f, 0.1f), {0.5, -1.0, 0.25},
                    {0.900000002, 0.925263519, 0.924730574});
}

TEST(AdamW, DecoupledWeightDecay) {
  expect_trajectory(AdamConfig::adamw(0.1f, 0.1f), {0.5, -1.0, 0.25},
                    {0.890000002, 0.917710354, 0.922202317});
}

TEST(AdamW, AmsGradKeepsTheLargestSecondMoment) {
  expect_trajectory<true>(AdamConfig::adam(0.1f), {1.0, 0.0, 0.0},
                          {0.900000001, 0.833027688, 0.781283787});
  expect_trajectory<false>(AdamConfig::adam(0.1f), {1.0, 0.0, 0.0},
                           {0.900000001, 0.832994177, 0.78119848});
}

TEST(Adam, FloatMatchesDouble) {
  Adam<float, 16> opt(AdamConfig::adam(0.1f));
  alignas(64) float p[16] = {1.0f};
  const float grads[3] = {0.5f, -1.0f, 0.25f};
  const double expected[3] = {0.900000002, 0.936610354, 0.95027942};
  for (int t = 0; t < 3; ++t) {
    alignas(64) float g[16] = {grads[t]};
    opt.step(p, g);
    EXPECT_NEAR(p[0], expected[t], 1e-6);
  }
}

TEST(Adam, NonFiniteGradientIsRejectedAndChangesNothing) {
  Adam<float, 32, true> opt(AdamConfig::adamw(0.01f));
  alignas(64) float p[32], g[32];
  for (int i = 0; i < 32; ++i) {
    p[i] = 0.1f * float(i);
    g[i] = 1.0f;
  }
  ASSERT_EQ(opt.step(p, g), StepStatus::Applied);
  float saved_p[32], saved_m[32];
  std::memcpy(saved_p, p, sizeof p);
  std::memcpy(saved_m, opt.first_moment(), sizeof saved_m);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    3e38f /* finite, but the norm overflows */}) {
    for (float& x : g) x = 1.0f;
    g[7] = bad;
    g[8] = bad;
    EXPECT_EQ(opt.step(p, g), StepStatus::RejectedNonFinite);
    EXPECT_EQ(0, std::memcmp(saved_p, p, sizeof p));
    EXPECT_EQ(0, std::memcmp(saved_m, opt.first_moment(), sizeof saved_m));
  }
  EXPECT_EQ(opt.rejected_steps(), 3u);
  EXPECT_EQ(opt.steps(), 1u);
}

TEST(Adam, InvalidConfigurationIsRefused) {
  EXPECT_FALSE(AdamConfig::adam(-1.0f).valid());
  AdamConfig c = AdamConfig::adamw(1e-3f);
  c.beta2 = 1.0f;
  EXPECT_FALSE(c.valid());
  Adam<float, 16> opt(c);
  alignas(64) float p[16] = {}, g[16] = {};
  EXPECT_EQ(opt.step(p, g), StepStatus::InvalidConfig);
}

TEST(ClipGradNorm, ScalesToMaxNorm) {
  alignas(64) double g[16] = {3.0, 4.0};
  const double norm = ccge::optim::clip_grad_norm<16>(g, 1.0);
  EXPECT_DOUBLE_EQ(norm, 5.0);
  EXPECT_NEAR(g[0], 3.0 / (5.0 + 1e-6), 1e-15);
  EXPECT_NEAR(g[1], 4.0 / (5.0 + 1e-6), 1e-15);
  alignas(64) double small[16] = {0.3, 0.4};
  EXPECT_DOUBLE_EQ(ccge::optim::clip_grad_norm<16>(small, 1.0), 0.5);
  EXPECT_EQ(small[0], 0.3);  // under the limit: untouched
}

TEST(Adam, ClippingBeforeTheUpdate) {
  AdamConfig c = AdamConfig::adam(0.1f);
  c.max_grad_norm = 1.0f;
  Adam<double, 16> opt(c);
  alignas(64) double p[16] = {}, g[16] = {30.0, 40.0};
  opt.step(p, g);
  EXPECT_NEAR(g[0], 0.6, 1e-6);  // clipped in place
  EXPECT_DOUBLE_EQ(opt.last_grad_norm(), 50.0);
  // First Adam step moves every coordinate by ~lr regardless of scale.
  EXPECT_NEAR(p[0], -0.1, 1e-6);
}

TEST(Polyak, AveragesAndCopies) {
  using Net = ccge::nn::Mlp<float, 3, 4, 2, ccge::nn::Tanh>;
  Net source, target;
  ccge::Rng rng(1), rng2(2);
  source.init(rng);
  target.init(rng2);
  Net before = target;
  ccge::optim::polyak_update(target, source, 0.02f);
  for (int i = 0; i < Net::kParams; ++i)
    EXPECT_NEAR(target.data()[i], 0.98f * before.data()[i] + 0.02f * source.data()[i], 1e-7f);
  ccge::optim::copy(target, source);
  EXPECT_EQ(0, std::memcmp(target.data(), source.data(), sizeof(float) * Net::kParams));
  ccge::optim::polyak_update(target, before, 1.0f);
  EXPECT_EQ(0, std::memcmp(target.data(), before.data(), sizeof(float) * Net::kParams));
}

// all_finite tests exponent bits; check it against std::isfinite on every special value, at
// the first, a middle and the last position (the loop vectorises: edges and tails matter).
template <typename T>
void expect_all_finite_matches_isfinite() {
  using L = std::numeric_limits<T>;
  constexpr int kN = 37;  // not a multiple of any vector width
  const T specials[] = {L::quiet_NaN(),   -L::quiet_NaN(), L::signaling_NaN(),
                        L::infinity(),    -L::infinity(),  L::max(),
                        -L::max(),        L::min(),        L::denorm_min(),
                        -L::denorm_min(), T(-0.0),         T(1)};
  for (int pos : {0, kN / 2, kN - 1}) {
    for (T special : specials) {
      alignas(64) T x[kN];
      for (int i = 0; i < kN; ++i) x[i] = T(0.5) * T(i) - T(3);
      x[pos] = special;
      const bool expected = std::isfinite(special);
      EXPECT_EQ(ccge::optim::all_finite<kN>(x), expected) << special << " at " << pos;
      EXPECT_EQ(ccge::optim::all_finite(x, kN), expected) << special << " at " << pos;
      EXPECT_TRUE(ccge::optim::all_finite(x, pos)) << "the elements before " << pos;
    }
  }
}

TEST(AllFinite, MatchesIsFiniteOnEverySpecialValue) {
  expect_all_finite_matches_isfinite<float>();
  expect_all_finite_matches_isfinite<double>();
}

// End to end: a small MLP fits a smooth function with AdamW (the loss must fall 20-fold).
TEST(Training, MlpFitsSineWithAdamW) {
  using Net = ccge::nn::Mlp<float, 1, 32, 32, 1, ccge::nn::Tanh>;
  static Net net;
  static Net::Gradient grad;
  static Net::Workspace<32> ws;
  static Adam<float, Net::kParams, true> opt(AdamConfig::adamw(3e-3f, 1e-4f));
  ccge::Rng rng(21);
  net.init(rng);
  auto batch_loss = [&](bool train) {
    Net::InputBatch<32> x;
    Net::OutputBatch<32> target;
    for (int j = 0; j < 32; ++j) {
      x(0, j) = rng.uniform(-3.0f, 3.0f);
      target(0, j) = std::sin(x(0, j));
    }
    const Net::OutputBatch<32> err = net.forward(x, ws) - target;
    if (train) {
      net.backward(ws, (2.0f / 32.0f) * err, &grad);
      opt.step(net.data(), grad.data());
    }
    return err.squaredNorm() / 32.0f;
  };
  float first = 0, last = 0;
  for (int i = 0; i < 20; ++i) first += batch_loss(false) / 20;
  for (int i = 0; i < 3000; ++i) batch_loss(true);
  for (int i = 0; i < 20; ++i) last += batch_loss(false) / 20;
  EXPECT_LT(last, first / 20) << "first " << first << " last " << last;
}

}  // namespace
