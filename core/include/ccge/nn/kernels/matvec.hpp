// Batch-1 dense layer y = W x + b (W column-major, Out x In): the inner loop of policy
// inference. Three paths, chosen at compile time:
//  - Cortex-M4F/M7, float, Out % 8 == 0: the hand-scheduled kernel (kernels/cortex_m.hpp);
//  - SIMD targets (Eigen vectorises, e.g. x86 AVX2/AVX-512): a sum of weight columns scaled
//    by the inputs, with several accumulators so that consecutive FMAs do not wait on each
//    other (docs/benchmarks.md: ~0.13 us at 20-64-64-8 where Eigen's GEMV took 0.26);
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
    // Independent accumulators hide the FMA latency: narrow outputs need more of them
    // (8 outputs are one AVX register, so 8 chains; 64 outputs are already 4 zmm chains).
    constexpr int kAcc = Out >= 64 ? 2 : (Out >= 32 ? 4 : 8);
    Vec acc[kAcc];
    acc[0] = Eigen::Map<const Vec>(b);
    for (int a = 1; a < kAcc; ++a) acc[a].setZero();
    int k = 0;
    for (; k + kAcc <= In; k += kAcc) {
#pragma GCC unroll 8
      for (int a = 0; a < kAcc; ++a)
        acc[a].noalias() += Eigen::Map<const Vec>(w + (k + a) * Out) * x[k + a];
    }
    for (; k < In; ++k) acc[0].noalias() += Eigen::Map<const Vec>(w + k * Out) * x[k];
#pragma GCC unroll 8
    for (int a = 1; a < kAcc; ++a) acc[0] += acc[a];
    Eigen::Map<Vec>{y} = acc[0];
#else
    Eigen::Map<Vec>{y}.noalias() = Eigen::Map<const Eigen::Matrix<T, Out, In> >(w) *
                                       Eigen::Map<const Eigen::Matrix<T, In, 1> >(x) +
                                   Eigen::Map<const Vec>(b);
#endif
  }
}

}  // namespace ccge::nn::kernels
