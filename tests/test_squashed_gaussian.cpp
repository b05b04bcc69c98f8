// The tanh-squashed Gaussian: log-probability against the closed form computed independently
// (density of u under N(mean, sigma) and the change of variables a = tanh(u), in double), and
// the reparameterised gradients against central differences.
#include "ccge/rl/squashed_gaussian.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ccge/rng.hpp"
#include "gradient_check.hpp"

namespace {

constexpr int kA = 3;
constexpr int kB = 4;
using SG = ccge::rl::SquashedGaussian<double, kA, kB>;
using M = SG::Matrix;

struct Inputs {
  M mean, log_std, eps;
  explicit Inputs(std::uint64_t seed) {
    ccge::Rng rng(seed);
    for (int i = 0; i < mean.size(); ++i) {
      mean.data()[i] = rng.uniform(-2.0f, 2.0f);
      log_std.data()[i] = rng.uniform(-1.5f, 0.5f);
      eps.data()[i] = rng.normal();
    }
  }
};

TEST(SquashedGaussian, LogProbMatchesTheClosedForm) {
  const Inputs in(5);
  SG sg;
  sg.forward(in.mean, in.log_std, in.eps);
  for (int j = 0; j < kB; ++j) {
    double want = 0.0;
    for (int i = 0; i < kA; ++i) {
      const double sigma = std::exp(in.log_std(i, j));
      const double u = in.mean(i, j) + sigma * in.eps(i, j);
      const double a = std::tanh(u);
      EXPECT_NEAR(sg.action(i, j), a, 1e-12);
      // log N(u; mean, sigma) - log |da/du|
      const double z = (u - in.mean(i, j)) / sigma;
      want += -0.5 * z * z - std::log(sigma) - 0.5 * std::log(2.0 * M_PI) - std::log(1.0 - a * a);
    }
    EXPECT_NEAR(sg.log_prob(0, j), want, 1e-9) << "sample " << j;
  }
}

TEST(SquashedGaussian, StableForSaturatedActions) {
  M mean = M::Constant(30.0), log_std = M::Constant(-3.0), eps = M::Zero();
  mean(0, 0) = -30.0;
  SG sg;
  sg.forward(mean, log_std, eps);
  EXPECT_TRUE(sg.log_prob.allFinite());
  // log(1 - tanh(30)^2) = 2 (log 2 - 30 - softplus(-60)) ~ 2 log 2 - 60
  const double per_dim = 3.0 - 0.5 * std::log(2.0 * M_PI) - (2.0 * std::log(2.0) - 60.0);
  EXPECT_NEAR(sg.log_prob(0, 1), 3 * per_dim, 1e-9);
}

TEST(SquashedGaussian, LogStdIsClampedAndGetsNoGradientThere) {
  M mean = M::Zero(), log_std = M::Zero(), eps = M::Ones();
  log_std(0, 0) = 5.0;    // above kLogStdMax = 2
  log_std(1, 0) = -30.0;  // below kLogStdMin = -20
  SG sg;
  sg.forward(mean, log_std, eps);
  EXPECT_NEAR(sg.sigma(0, 0), std::exp(2.0), 1e-12);
  EXPECT_NEAR(sg.sigma(1, 0), std::exp(-20.0), 1e-20);
  M d_mean, d_log_std;
  sg.backward(M::Ones(), SG::Row::Ones(), d_mean, d_log_std);
  EXPECT_EQ(d_log_std(0, 0), 0.0);
  EXPECT_EQ(d_log_std(1, 0), 0.0);
  EXPECT_NE(d_log_std(2, 0), 0.0);
}

// L = sum(w .* a) + sum(c .* log pi): gradients by central differences, eps fixed.
TEST(SquashedGaussian, GradientsMatchFiniteDifferences) {
  Inputs in(9);
  M w;
  SG::Row c;
  ccge::Rng rng(10);
  for (int i = 0; i < w.size(); ++i) w.data()[i] = rng.normal();
  for (int i = 0; i < c.size(); ++i) c.data()[i] = rng.normal();
  SG sg;
  auto loss = [&] {
    sg.forward(in.mean, in.log_std, in.eps);
    return (w.array() * sg.action.array()).sum() + (c.array() * sg.log_prob.array()).sum();
  };
  loss();
  M d_mean, d_log_std;
  sg.backward(w, c, d_mean, d_log_std);
  ccge::test::RelativeError err_mean, err_std;
  for (int i = 0; i < in.mean.size(); ++i) {
    err_mean.add(d_mean.data()[i], ccge::test::central_difference(in.mean.data(), i, 1e-6, loss));
    err_std.add(d_log_std.data()[i],
                ccge::test::central_difference(in.log_std.data(), i, 1e-6, loss));
  }
  EXPECT_LT(err_mean.value(), 1e-6);
  EXPECT_LT(err_std.value(), 1e-6);
}

}  // namespace
