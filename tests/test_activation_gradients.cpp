// Finite-difference checks of every activation, of single dense layers with each activation,
// and of whole MLPs, for parameters and inputs, in double (rel. error < 1e-6) and float (< 1e-2).
#include "ccge/nn/mlp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "gradient_check.hpp"

namespace {

using ccge::nn::Activation;
using ccge::test::central_difference;
using ccge::test::RelativeError;

template <typename T>
constexpr double tolerance() {
  return std::is_same_v<T, double> ? 1e-6 : 1e-2;
}
template <typename T>
constexpr T fd_step() {
  // float: small enough to stay off ReLU kinks at the seeds used, large enough that
  // rounding (~6e-8 / h relative) stays far below the 1e-2 tolerance.
  return std::is_same_v<T, double> ? T(1e-6) : T(1e-3);
}

// Element-wise: d f(z) / dz from the output-based derivative against a central difference.
template <typename T, Activation Act>
void check_activation() {
  using V = Eigen::Matrix<T, 64, 1>;
  ccge::Rng rng(17);
  V z;
  for (int i = 0; i < 64; ++i) {
    float x = rng.uniform(-4.0f, 4.0f);
    if (Act == Activation::ReLU && std::abs(x) < 0.1f) x += 0.5f;  // stay off the kink
    z(i) = static_cast<T>(x);
  }
  V a = z;
  ccge::nn::activate_in_place<Act>(a);
  V d = V::Ones();
  ccge::nn::multiply_by_derivative<Act>(d, a);
  RelativeError err;
  for (int i = 0; i < 64; ++i) {
    Eigen::Matrix<T, 1, 1> p, m;
    p(0) = z(i) + fd_step<T>();
    m(0) = z(i) - fd_step<T>();
    ccge::nn::activate_in_place<Act>(p);
    ccge::nn::activate_in_place<Act>(m);
    err.add(static_cast<double>(d(i)),
            static_cast<double>(p(0) - m(0)) / (2.0 * static_cast<double>(fd_step<T>())));
  }
  EXPECT_LT(err.value(), tolerance<T>()) << ccge::nn::to_string(Act);
}

TEST(ActivationGradient, AllActivationsDouble) {
  check_activation<double, Activation::Identity>();
  check_activation<double, Activation::ReLU>();
  check_activation<double, Activation::Tanh>();
  check_activation<double, Activation::Softplus>();
}

TEST(ActivationGradient, AllActivationsFloat) {
  check_activation<float, Activation::Identity>();
  check_activation<float, Activation::ReLU>();
  check_activation<float, Activation::Tanh>();
  check_activation<float, Activation::Softplus>();
}

TEST(ActivationValues, HandWorked) {
  Eigen::Matrix<double, 4, 1> z(-2.0, -0.5, 0.0, 3.0);
  auto relu = z;
  ccge::nn::activate_in_place<Activation::ReLU>(relu);
  EXPECT_EQ(relu, Eigen::Vector4d(0, 0, 0, 3));
  auto th = z;
  ccge::nn::activate_in_place<Activation::Tanh>(th);
  EXPECT_NEAR(th(1), -0.46211715726000974, 1e-15);
  auto sp = z;
  ccge::nn::activate_in_place<Activation::Softplus>(sp);
  EXPECT_NEAR(sp(0), 0.12692801104297263, 1e-15);  // log(1 + e^-2)
  EXPECT_NEAR(sp(2), 0.69314718055994531, 1e-15);  // log 2
  EXPECT_NEAR(sp(3), 3.0485873515737420, 1e-14);
  Eigen::Matrix<float, 2, 1> big(100.0f, -100.0f);  // no overflow
  ccge::nn::activate_in_place<Activation::Softplus>(big);
  EXPECT_FLOAT_EQ(big(0), 100.0f);
  EXPECT_GE(big(1), 0.0f);
  EXPECT_LT(big(1), 1e-40f);
}

// loss = sum(c .* net(x)) over a batch, so dLoss/dOutput = c.
template <typename Net, int Batch>
struct MlpGradientCheck {
  using T = typename Net::Scalar;
  Net net;
  typename Net::Gradient grad;
  typename Net::template Workspace<Batch> ws;
  typename Net::template InputBatch<Batch> x;
  typename Net::template OutputBatch<Batch> c;

  explicit MlpGradientCheck(std::uint64_t seed) {
    ccge::Rng rng(seed);
    net.init(rng);
    for (int j = 0; j < Batch; ++j)
      for (int i = 0; i < Net::kInputs; ++i) x(i, j) = static_cast<T>(rng.uniform(-1.0f, 1.0f));
    for (int j = 0; j < Batch; ++j)
      for (int i = 0; i < Net::kOutputs; ++i) c(i, j) = static_cast<T>(rng.normal());
  }

  T loss() { return (net.forward(x, ws).array() * c.array()).sum(); }

  void run(double tol, T h) {
    net.forward(x, ws);
    net.backward(ws, c, &grad, {.input_gradient = true});
    const typename Net::template InputBatch<Batch> dx = ws.input_gradient();

    RelativeError param_err;
    check_layers<0>(param_err, h);
    EXPECT_LT(param_err.value(), tol) << "parameter gradient";

    RelativeError input_err;
    for (int j = 0; j < Batch; ++j)
      for (int i = 0; i < Net::kInputs; ++i) {
        const double numeric = central_difference(&x(i, j), 0, h, [&] { return loss(); });
        input_err.add(static_cast<double>(dx(i, j)), numeric);
      }
    EXPECT_LT(input_err.value(), tol) << "input gradient";
  }

  template <int L>
  void check_layers(RelativeError& err, T h) {
    auto w = net.template weight<L>();
    auto gw = grad.template weight<L>();
    for (int r = 0; r < w.rows(); ++r)
      for (int k = 0; k < w.cols(); ++k)
        err.add(static_cast<double>(gw(r, k)),
                central_difference(&w(r, k), 0, h, [&] { return loss(); }));
    auto b = net.template bias<L>();
    auto gb = grad.template bias<L>();
    for (int r = 0; r < b.size(); ++r)
      err.add(static_cast<double>(gb(r)), central_difference(&b(r), 0, h, [&] { return loss(); }));
    if constexpr (L + 1 < Net::kLayers) check_layers<L + 1>(err, h);
  }
};

template <typename Net, int Batch = 4>
void check_mlp(std::uint64_t seed = 1) {
  using T = typename Net::Scalar;
  auto check = std::make_unique<MlpGradientCheck<Net, Batch>>(seed);
  SCOPED_TRACE(typeid(Net).name());
  check->run(tolerance<T>(), fd_step<T>());
}

// One dense layer with each activation.
TEST(LayerGradient, Double) {
  check_mlp<ccge::nn::Mlp<double, 5, 3, ccge::nn::Identity>>();
  check_mlp<ccge::nn::Mlp<double, 5, 3, ccge::nn::ReLU, ccge::nn::ReLU>>();
  check_mlp<ccge::nn::Mlp<double, 5, 3, ccge::nn::Tanh, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<double, 5, 3, ccge::nn::Softplus, ccge::nn::Softplus>>();
}

TEST(LayerGradient, Float) {
  check_mlp<ccge::nn::Mlp<float, 5, 3, ccge::nn::Identity>>();
  check_mlp<ccge::nn::Mlp<float, 5, 3, ccge::nn::ReLU, ccge::nn::ReLU>>();
  check_mlp<ccge::nn::Mlp<float, 5, 3, ccge::nn::Tanh, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<float, 5, 3, ccge::nn::Softplus, ccge::nn::Softplus>>();
}

// Whole MLPs: every hidden activation, odd widths, batch 1 and batch > 1.
TEST(MlpGradient, Double) {
  check_mlp<ccge::nn::Mlp<double, 6, 9, 7, 3, ccge::nn::ReLU>>();
  check_mlp<ccge::nn::Mlp<double, 6, 9, 7, 3, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<double, 6, 9, 7, 3, ccge::nn::Softplus, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<double, 20, 64, 64, 8, ccge::nn::ReLU>, 3>();
  check_mlp<ccge::nn::Mlp<double, 4, 5, 1, ccge::nn::Tanh>, 1>();
  check_mlp<ccge::nn::Mlp<double, 1, 5, 2, ccge::nn::Softplus>, 2>();
}

TEST(MlpGradient, Float) {
  check_mlp<ccge::nn::Mlp<float, 6, 9, 7, 3, ccge::nn::ReLU>>(2);
  check_mlp<ccge::nn::Mlp<float, 6, 9, 7, 3, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<float, 6, 9, 7, 3, ccge::nn::Softplus, ccge::nn::Tanh>>();
  check_mlp<ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::Tanh>, 2>();
}

}  // namespace
