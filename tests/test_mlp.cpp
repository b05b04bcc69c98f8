#include "ccge/nn/mlp.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

namespace {

using Net = ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>;

TEST(MlpShape, CompileTimeFacts) {
  static_assert(Net::kLayers == 3);
  static_assert(Net::kInputs == 20 && Net::kOutputs == 8);
  static_assert(Net::kLogicalParams == 20 * 64 + 64 + 64 * 64 + 64 + 64 * 8 + 8);
  static_assert(Net::kMacsPerSample == 20 * 64 + 64 * 64 + 64 * 8);
  static_assert(Net::kHiddenActivation == ccge::nn::Activation::ReLU);
  static_assert(Net::kOutputActivation == ccge::nn::Activation::Identity);
  static_assert(Net::weight_offset(1) % 16 == 0 && Net::bias_offset(2) % 16 == 0);
  using Head = ccge::nn::Mlp<double, 3, 2, ccge::nn::Tanh, ccge::nn::Softplus>;
  static_assert(Head::kLayers == 1 && Head::kOutputActivation == ccge::nn::Softplus);
  SUCCEED();
}

// Reference forward in double with plain loops (a[] holds the current layer's values).
template <int L, typename N>
void reference_layer(const N& net, double* a) {
  const auto w = net.template weight<L>();
  const auto b = net.template bias<L>();
  double z[256];
  for (int r = 0; r < w.rows(); ++r) {
    double s = b(r);
    for (int c = 0; c < w.cols(); ++c) s += double(w(r, c)) * a[c];
    const bool last = L + 1 == N::kLayers;
    const auto act = last ? N::kOutputActivation : N::kHiddenActivation;
    if (act == ccge::nn::Activation::ReLU) s = s > 0 ? s : 0;
    if (act == ccge::nn::Activation::Tanh) s = std::tanh(s);
    if (act == ccge::nn::Activation::Softplus) s = std::log1p(std::exp(s));
    z[r] = s;
  }
  for (int r = 0; r < w.rows(); ++r) a[r] = z[r];
  if constexpr (L + 1 < N::kLayers) reference_layer<L + 1>(net, a);
}

TEST(Mlp, ForwardMatchesPlainLoops) {
  auto net = std::make_unique<Net>();
  auto ws = std::make_unique<Net::Workspace<5>>();
  ccge::Rng rng(3);
  net->init(rng);
  Net::InputBatch<5> x;
  for (int i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(-1.0f, 1.0f);
  const Net::OutputBatch<5> y = net->forward(x, *ws);
  for (int j = 0; j < 5; ++j) {
    double a[256];
    for (int i = 0; i < 20; ++i) a[i] = x(i, j);
    reference_layer<0>(*net, a);
    for (int i = 0; i < 8; ++i) EXPECT_NEAR(y(i, j), a[i], 1e-5 * (1 + std::abs(a[i])));
  }
}

TEST(Mlp, BatchEqualsSamplesOneByOne) {
  using TanhNet = ccge::nn::Mlp<float, 7, 33, 5, ccge::nn::Tanh>;
  TanhNet net;
  TanhNet::Workspace<9> ws9;
  TanhNet::Workspace<1> ws1;
  ccge::Rng rng(4);
  net.init(rng);
  TanhNet::InputBatch<9> x;
  for (int i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
  const TanhNet::OutputBatch<9> y = net.forward(x, ws9);
  for (int j = 0; j < 9; ++j) {
    const TanhNet::OutputBatch<1> yj = net.forward(x.col(j), ws1);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(y(i, j), yj(i), 1e-6f);
  }
}

TEST(Mlp, WeightsAreColumnMajorInTheFlatArray) {
  ccge::nn::Mlp<float, 3, 2, ccge::nn::Identity> net;
  auto w = net.weight<0>();
  w << 1, 2, 3, 4, 5, 6;  // row by row: w(0, *) = 1 2 3, w(1, *) = 4 5 6
  const float* p = net.data() + decltype(net)::weight_offset(0);
  const float column_major[6] = {1, 4, 2, 5, 3, 6};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(p[i], column_major[i]);
}

TEST(Mlp, AccumulateAddsToGradient) {
  using Small = ccge::nn::Mlp<double, 4, 6, 2, ccge::nn::Softplus>;
  Small net;
  Small::Gradient g1, g2;
  Small::Workspace<3> ws;
  ccge::Rng rng(8);
  net.init(rng);
  Small::InputBatch<3> x = Small::InputBatch<3>::Random();
  Small::OutputBatch<3> d = Small::OutputBatch<3>::Random();
  net.forward(x, ws);
  net.backward(ws, d, &g1);
  net.backward(ws, d, &g2);
  net.backward(ws, d, &g2, {.accumulate = true});
  for (int i = 0; i < Small::kParams; ++i) EXPECT_NEAR(g2.data()[i], 2 * g1.data()[i], 1e-12);
}

// PyTorch default initialisation: U(-1/sqrt(in), 1/sqrt(in)) for weights and biases.
TEST(MlpInit, UniformFanInStatistics) {
  using Wide = ccge::nn::Mlp<float, 100, 256, 256, ccge::nn::ReLU>;
  auto net = std::make_unique<Wide>();
  ccge::Rng rng(12);
  net->init(rng);
  auto check = [](const auto& m, double fan_in) {
    const double bound = 1.0 / std::sqrt(fan_in);
    double sum = 0, sum2 = 0, max_abs = 0;
    const auto n = static_cast<double>(m.size());
    for (int i = 0; i < m.size(); ++i) {
      const double v = m.data()[i];
      sum += v;
      sum2 += v * v;
      max_abs = std::max(max_abs, std::abs(v));
    }
    EXPECT_LE(max_abs, bound);
    EXPECT_GT(max_abs, 0.95 * bound);
    EXPECT_NEAR(sum / n, 0.0, 4 * bound / std::sqrt(3 * n));
    EXPECT_NEAR(sum2 / n, bound * bound / 3.0, 0.05 * bound * bound / 3.0);
  };
  check(net->weight<0>(), 100);
  check(net->weight<1>(), 256);
  check(net->bias<1>(), 256);
  // Same seed, same network; different seed, different network.
  auto again = std::make_unique<Wide>();
  ccge::Rng rng2(12);
  again->init(rng2);
  EXPECT_EQ(0, std::memcmp(net->data(), again->data(), sizeof(float) * Wide::kParams));
  ccge::Rng rng3(13);
  again->init(rng3);
  EXPECT_NE(0, std::memcmp(net->data(), again->data(), sizeof(float) * Wide::kParams));
}

}  // namespace
