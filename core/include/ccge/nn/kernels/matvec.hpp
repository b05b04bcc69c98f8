// Batch-1 dense layer y = W x + b (W column-major, Out x In): the inner loop of policy
// inference. Three paths, chosen at compile time:
//  - Cortex-M4F/M7, float, Out % 8 == 0: the hand-scheduled kernel (kernels/cortex_m.hpp);
//  - SIMD targets (Eigen vectorises, e.g. x86 AVX2/AVX-512): a sum of weight columns scaled
//    by the inputs, with two accumulators so that consecutive FMAs do not wait on each other
//    (~1.3x the FLOP floor at 20-64-64-8 where Eigen's GEMV takes ~2.1x);
//  - otherwise Eigen's matrix-vector product.
#pragma once

#include <type_traits>

#include "ccge/eigen.hpp"
#include "ccge/nn/kernels/cortex_m.hpp"

namespace ccge::nn::kernels {

template <typename T, int Out, int In>
inline void matvec_bias(const T* w, const T* b, const T* x, T* y) noexcept {
  using Vec = Eigen::Matrix<T, Out, 1>;
  if constexpr (std::is_same_v<T, float> && cortex_m::kHasMatvecKernel && Out % 8 == 0) {
    cortex_m::matvec_bias<Out, In>(w, b, x, y);
  } else {
#if defined(EIGEN_VECTORIZE)
    Vec acc0 = Eigen::Map<const Vec>(b);
    Vec acc1 = Vec::Zero();
    int k = 0;
    for (; k + 1 < In; k += 2) {
      acc0.noalias() += Eigen::Map<const Vec>(w + k * Out) * x[k];
      acc1.noalias() += Eigen::Map<const Vec>(w + (k + 1) * Out) * x[k + 1];
    }
    if (k < In) acc0.noalias() += Eigen::Map<const Vec>(w + k * Out) * x[k];
    Eigen::Map<Vec>{y} = acc0 + acc1;
#else
    Eigen::Map<Vec>{y}.noalias() = Eigen::Map<const Eigen::Matrix<T, Out, In> >(w) *
                                       Eigen::Map<const Eigen::Matrix<T, In, 1> >(x) +
                                   Eigen::Map<const Vec>(b);
#endif
  }
}

}  // namespace ccge::nn::kernels
