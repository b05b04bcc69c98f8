// Batch-1 dense layer y = W x + b (W column-major, Out x In): the inner loop of policy
// inference; and matvec2_bias, the same for two input columns at once (the CCGE decision
// evaluates each critic at the policy's and the oracle's action). Four paths, chosen at
// compile time:
//  - Cortex-M4F/M7, float, Out % 8 == 0: the hand-scheduled kernels (kernels/cortex_m.hpp),
//    for two columns one that loads each weight once;
//  - AVX-512, float, Out % 16 == 0 or Out == 8: intrinsics, fully unrolled over the inputs,
//    two interleaved accumulator sets per 64-row block, the ReLU applied on the store when
//    asked (kMatvecFusesRelu); eight outputs take two weight columns per 16-lane load. At
//    these sizes the layer is bound by L1 load bandwidth (one weight vector per FMA), so
//    what is saved is every pass that is not a weight load (docs/benchmarks.md);
//  - other SIMD targets (Eigen vectorises, e.g. AVX2): a sum of weight columns scaled by the
//    inputs, with several accumulators so that consecutive FMAs do not wait on each other;
//  - otherwise Eigen's matrix-vector product.
#pragma once

#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "ccge/eigen.hpp"
#include "ccge/nn/kernels/cortex_m.hpp"

namespace ccge::nn::kernels {

// Whether matvec_bias / matvec2_bias<..., Relu = true> exist for this shape: the kernel then
// applies max(0, .) on its store and the caller skips its activation pass.
template <typename T, int Out, int In>
inline constexpr bool kMatvecFusesRelu =
#if defined(__AVX512F__)
    std::is_same_v<T, float> && (Out % 16 == 0 || (Out == 8 && In % 2 == 0));
#else
    false;
#endif

#if defined(__AVX512F__)
namespace detail {
inline __m512 relu_if(__m512 v, bool relu) noexcept {
  return relu ? _mm512_max_ps(v, _mm512_setzero_ps()) : v;
}

// Rows [r0, r0 + 16 RB) of Y = W X + b 1^T for C input columns (X and Y column-major: column
// c of X at x + c In, of Y at y + c Out). Two accumulator sets per column (even and odd k) give
// 2 C RB independent FMA chains; each weight vector is loaded once for all C columns, and the
// loop over k has a compile-time trip count.
template <int C, int RB, int Out, int In, bool Relu>
inline void matvec_rows_avx512(const float* w, const float* b, const float* x, float* y,
                               int r0) noexcept {
  __m512 even[C][RB], odd[C][RB];
#pragma GCC unroll 16
  for (int i = 0; i < RB; ++i) {
    const __m512 bias = _mm512_loadu_ps(b + r0 + 16 * i);
#pragma GCC unroll 2
    for (int c = 0; c < C; ++c) {
      even[c][i] = bias;
      odd[c][i] = _mm512_setzero_ps();
    }
  }
  const float* col = w + r0;
#pragma GCC unroll 32
  for (int k = 0; k + 2 <= In; k += 2) {
    __m512 s0[C], s1[C];
#pragma GCC unroll 2
    for (int c = 0; c < C; ++c) {
      s0[c] = _mm512_set1_ps(x[c * In + k]);
      s1[c] = _mm512_set1_ps(x[c * In + k + 1]);
    }
#pragma GCC unroll 16
    for (int i = 0; i < RB; ++i) {
      const __m512 v = _mm512_loadu_ps(col + k * Out + 16 * i);
      const __m512 u = _mm512_loadu_ps(col + (k + 1) * Out + 16 * i);
#pragma GCC unroll 2
      for (int c = 0; c < C; ++c) {
        even[c][i] = _mm512_fmadd_ps(v, s0[c], even[c][i]);
        odd[c][i] = _mm512_fmadd_ps(u, s1[c], odd[c][i]);
      }
    }
  }
  if constexpr (In % 2 != 0) {
#pragma GCC unroll 16
    for (int i = 0; i < RB; ++i) {
      const __m512 v = _mm512_loadu_ps(col + (In - 1) * Out + 16 * i);
#pragma GCC unroll 2
      for (int c = 0; c < C; ++c)
        even[c][i] = _mm512_fmadd_ps(v, _mm512_set1_ps(x[c * In + In - 1]), even[c][i]);
    }
  }
#pragma GCC unroll 16
  for (int i = 0; i < RB; ++i)
#pragma GCC unroll 2
    for (int c = 0; c < C; ++c)
      _mm512_storeu_ps(y + c * Out + r0 + 16 * i,
                       relu_if(_mm512_add_ps(even[c][i], odd[c][i]), Relu));
}

// All rows (Out % 16 == 0): blocks of 64 (4 vectors), then the remainder.
template <int C, int Out, int In, bool Relu>
inline void matvec_blocks_avx512(const float* w, const float* b, const float* x,
                                 float* y) noexcept {
  constexpr int kFull = Out / 64, kRest = (Out % 64) / 16;
  for (int blk = 0; blk < kFull; ++blk)
    matvec_rows_avx512<C, 4, Out, In, Relu>(w, b, x, y, 64 * blk);
  if constexpr (kRest > 0) matvec_rows_avx512<C, kRest, Out, In, Relu>(w, b, x, y, 64 * kFull);
}

// Eight outputs: columns k and k + 1 are one 16-lane vector of W; the matching inputs
// [x_k x8, x_(k+1) x8] are spread from a vector of 16 inputs by a permute. Four accumulators;
// the two halves are added at the end. In must be even.
template <int In, bool Relu>
inline void matvec8_avx512(const float* w, const float* b, const float* x, float* y) noexcept {
  static_assert(In % 2 == 0);
  __m512 acc[4] = {_mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps(),
                   _mm512_setzero_ps()};
  const __m512i pair = _mm512_set_epi32(1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0);
#pragma GCC unroll 16
  for (int k = 0; k < In; k += 16) {
    constexpr int kFull = In / 16;
    const int left = In - k;  // inputs from k on (the last block may be partial)
    const __m512 xv = k / 16 < kFull
                          ? _mm512_loadu_ps(x + k)
                          : _mm512_maskz_loadu_ps(static_cast<__mmask16>((1u << left) - 1u), x + k);
#pragma GCC unroll 8
    for (int p = 0; p < 8; ++p) {
      if (2 * p >= left) break;
      const __m512 s = _mm512_permutexvar_ps(_mm512_add_epi32(pair, _mm512_set1_epi32(2 * p)), xv);
      acc[p & 3] = _mm512_fmadd_ps(_mm512_loadu_ps(w + (k + 2 * p) * 8), s, acc[p & 3]);
    }
  }
  const __m512 sum = _mm512_add_ps(_mm512_add_ps(acc[0], acc[1]), _mm512_add_ps(acc[2], acc[3]));
  __m256 r = _mm256_add_ps(_mm512_castps512_ps256(sum), _mm512_extractf32x8_ps(sum, 1));
  r = _mm256_add_ps(r, _mm256_loadu_ps(b));
  if constexpr (Relu) r = _mm256_max_ps(r, _mm256_setzero_ps());
  _mm256_storeu_ps(y, r);
}

template <int Out, int In, bool Relu>
inline void matvec_avx512(const float* w, const float* b, const float* x, float* y) noexcept {
  if constexpr (Out == 8) {
    matvec8_avx512<In, Relu>(w, b, x, y);
  } else {
    matvec_blocks_avx512<1, Out, In, Relu>(w, b, x, y);
  }
}
}  // namespace detail
#endif

template <typename T, int Out, int In, bool Relu = false>
inline void matvec_bias(const T* w, const T* b, const T* x, T* y) noexcept {
  static_assert(!Relu || kMatvecFusesRelu<T, Out, In>, "no fused ReLU for this shape");
  using Vec = Eigen::Matrix<T, Out, 1>;
  if constexpr (std::is_same_v<T, float> && cortex_m::kHasMatvecKernel && Out % 8 == 0) {
    cortex_m::matvec_bias<Out, In>(w, b, x, y);
#if defined(__AVX512F__)
  } else if constexpr (kMatvecFusesRelu<T, Out, In>) {
    detail::matvec_avx512<Out, In, Relu>(w, b, x, y);
#endif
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

// Two columns: Y = W X + b 1^T with X = [x0 x1] (In x 2 column-major) and Y (Out x 2). On
// SIMD hosts with 16 or more outputs each weight column is loaded once for both inputs (two
// independent FMA chains per load), and so on Cortex-M4F/M7 with Out % 8 == 0 (the two-column
// kernel of kernels/cortex_m.hpp: 1.14 instructions per multiply-accumulate at 128 x 128
// against 1.24 for two batch-1 passes); elsewhere it is two batch-1 products. Measured with
// AVX-512: 64x64 in 113 ns against 2 x 69, 64x28 in 50 against 2 x 31.
template <typename T, int Out, int In, bool Relu = false>
inline void matvec2_bias(const T* w, const T* b, const T* x, T* y) noexcept {
  static_assert(!Relu || kMatvecFusesRelu<T, Out, In>, "no fused ReLU for this shape");
#if CCGE_NN_CORTEX_M_KERNELS
  if constexpr (std::is_same_v<T, float> && Out % 8 == 0) {
    cortex_m::matvec2_bias<Out, In>(w, b, x, y);
    return;
  }
#endif
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float> && Out % 16 == 0) {
    detail::matvec_blocks_avx512<2, Out, In, Relu>(w, b, x, y);
    return;
  }
#endif
#if defined(EIGEN_VECTORIZE)
  // Below 16 outputs the columns are narrower than a vector: two batch-1 products are faster.
  if constexpr (Out >= 16 &&
                !(std::is_same_v<T, float> && cortex_m::kHasMatvecKernel && Out % 8 == 0)) {
    using Vec = Eigen::Matrix<T, Out, 1>;
    constexpr int kAcc = Out >= 32 ? 2 : 4;
    Vec acc0[kAcc], acc1[kAcc];
    acc0[0] = Eigen::Map<const Vec>(b);
    acc1[0] = acc0[0];
    for (int a = 1; a < kAcc; ++a) {
      acc0[a].setZero();
      acc1[a].setZero();
    }
    const T* x1 = x + In;
    int k = 0;
    for (; k + kAcc <= In; k += kAcc) {
#pragma GCC unroll 4
      for (int a = 0; a < kAcc; ++a) {
        const Eigen::Map<const Vec> col(w + (k + a) * Out);
        acc0[a].noalias() += col * x[k + a];
        acc1[a].noalias() += col * x1[k + a];
      }
    }
    for (; k < In; ++k) {
      const Eigen::Map<const Vec> col(w + k * Out);
      acc0[0].noalias() += col * x[k];
      acc1[0].noalias() += col * x1[k];
    }
#pragma GCC unroll 4
    for (int a = 1; a < kAcc; ++a) {
      acc0[0] += acc0[a];
      acc1[0] += acc1[a];
    }
    Eigen::Map<Vec>{y} = acc0[0];
    Eigen::Map<Vec>{y + Out} = acc1[0];
    return;
  }
#endif
  matvec_bias<T, Out, In, Relu>(w, b, x, y);
  matvec_bias<T, Out, In, Relu>(w, b, x + In, y + Out);
}

}  // namespace ccge::nn::kernels
