#pragma once
// The batched float path of an Mlp checked against the same network in double. Shared by
// test_mlp_batched_64.cpp and test_mlp_batched_256.cpp: the network shapes are split over two
// files so that the (heavy, mostly under ASan+UBSan) instantiations compile in parallel.

#include "ccge/nn/mlp.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace ccge::test {

// The batched float path (on AVX-512 hosts: the GEMM with fused bias, ReLU and derivative
// epilogues, packed and register-transposed panels, the row-sum bias gradient) against the
// same network in double (Eigen's products): outputs, every parameter gradient and the input
// gradient.
template <typename FloatNet, typename DoubleNet, int Batch>
void check_batched_float_against_double(std::uint64_t seed) {
  static FloatNet f;
  static DoubleNet d;
  static typename FloatNet::Gradient gf;
  static typename DoubleNet::Gradient gd;
  static typename FloatNet::template Workspace<Batch> wf;
  static typename DoubleNet::template Workspace<Batch> wd;
  static_assert(FloatNet::kParams == DoubleNet::kParams);
  ccge::Rng rng(seed);
  f.init(rng);
  for (int i = 0; i < FloatNet::kParams; ++i) d.data()[i] = f.data()[i];
  for (int i = 0; i < wf.input().size(); ++i) {
    wf.input().data()[i] = rng.normal();
    wd.input().data()[i] = wf.input().data()[i];
  }
  typename FloatNet::template OutputBatch<Batch> df;
  for (int i = 0; i < df.size(); ++i) df.data()[i] = rng.normal();
  const typename DoubleNet::template OutputBatch<Batch> dd = df.template cast<double>();
  f.forward(wf);
  d.forward(wd);
  for (int i = 0; i < wf.output().size(); ++i)
    ASSERT_NEAR(wf.output().data()[i], wd.output().data()[i],
                1e-4 * (1 + std::abs(wd.output().data()[i])))
        << "output " << i;
  for (int round = 0; round < 2; ++round) {  // overwrite, then accumulate
    const bool accumulate = round == 1;
    f.backward(wf, df, &gf, {.input_gradient = true, .accumulate = accumulate});
    d.backward(wd, dd, &gd, {.input_gradient = true, .accumulate = accumulate});
    double scale = 0;
    for (int i = 0; i < FloatNet::kParams; ++i) scale = std::max(scale, std::abs(gd.data()[i]));
    for (int i = 0; i < FloatNet::kParams; ++i)
      ASSERT_NEAR(gf.data()[i], gd.data()[i], 1e-5 * scale) << "parameter gradient " << i;
    for (int i = 0; i < wf.input_gradient().size(); ++i)
      ASSERT_NEAR(wf.input_gradient().data()[i], wd.input_gradient().data()[i],
                  1e-4 * (1 + std::abs(wd.input_gradient().data()[i])))
          << "input gradient " << i;
  }
  // The last 4 inputs' gradient alone (the critics' action rows in the actor step): the same
  // values as the full input gradient's bottom rows, and the same bits where the AVX-512 GEMM
  // computes both (same kernel, same summation order per element).
  constexpr int kTail = 4;
  // (Copies: the tail is written over the full input gradient's storage.)
  const Eigen::Matrix<float, kTail, Batch> full_tail =
      wf.input_gradient().template bottomRows<kTail>();
  const Eigen::Matrix<double, kTail, Batch> full_tail_double =
      wd.input_gradient().template bottomRows<kTail>();
  f.template backward_input_tail<kTail>(wf, df);
  d.template backward_input_tail<kTail>(wd, dd);
  constexpr bool kSameKernel = FloatNet::template kCanTransposeInputGradient<Batch>;
  const auto tail_float = wf.template input_gradient_tail<kTail>();
  const auto tail_double = wd.template input_gradient_tail<kTail>();
  for (int j = 0; j < Batch; ++j)
    for (int r = 0; r < kTail; ++r) {
      const float tail = tail_float(r, j);
      ASSERT_NEAR(tail, tail_double(r, j), 1e-4 * (1 + std::abs(tail_double(r, j))))
          << "tail input gradient " << r << ", sample " << j;
      ASSERT_NEAR(tail_double(r, j), full_tail_double(r, j), 1e-12)
          << "double tail against the full input gradient " << r << ", sample " << j;
      if constexpr (kSameKernel) {
        ASSERT_EQ(tail, full_tail(r, j)) << "tail bits " << r << ", sample " << j;
      } else {
        ASSERT_NEAR(tail, full_tail(r, j), 1e-5 * (1 + std::abs(full_tail(r, j))));
      }
    }
}

}  // namespace ccge::test
