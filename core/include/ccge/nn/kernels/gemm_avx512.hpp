// Register-blocked single-precision GEMM for AVX-512, for the fixed sizes of the batched
// forward and weight-gradient products (docs/benchmarks.md has the measured effect):
//   C(M x N) (+)= A(M x K) * B(K x N)
// with A column-major (A(i, k) = a[i + k * LDA]), B addressed by compile-time strides
// (B(k, j) = b[k * BK + j * BJ], so B may be a matrix or the transpose of one) and C
// column-major (C(i, j) = c[i + j * LDC]). A 32 x 12 block of C stays in 24 zmm registers while
// K streams past: per k, two loads of A, twelve broadcasts of B and 24 FMAs. Rows beyond M are
// masked (masked loads do not fault), so any M works; N is split into blocks of 12 plus one
// narrower tail block. No packing: the operands of these layers fit in L1/L2.
#pragma once

#if defined(__AVX512F__)
#include <immintrin.h>

namespace ccge::nn::kernels::avx512 {

inline constexpr bool kAvailable = true;

namespace detail {

// One block of V (1 or 2) x 16 rows and NR columns.
template <int V, int NR, int K, int LDA, int BK, int BJ, int LDC, bool Accumulate>
inline void gemm_block(const float* a, const float* b, float* c, __mmask16 m0,
                       __mmask16 m1) noexcept {
  __m512 c0[NR], c1[NR];
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j) {
    if constexpr (Accumulate) {
      c0[j] = _mm512_maskz_loadu_ps(m0, c + j * LDC);
      if constexpr (V == 2) c1[j] = _mm512_maskz_loadu_ps(m1, c + 16 + j * LDC);
    } else {
      c0[j] = _mm512_setzero_ps();
      if constexpr (V == 2) c1[j] = _mm512_setzero_ps();
    }
  }
  for (int k = 0; k < K; ++k) {
    const __m512 a0 = _mm512_maskz_loadu_ps(m0, a + k * LDA);
    __m512 a1 = _mm512_setzero_ps();
    if constexpr (V == 2) a1 = _mm512_maskz_loadu_ps(m1, a + 16 + k * LDA);
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      const __m512 bkj = _mm512_set1_ps(b[k * BK + j * BJ]);
      c0[j] = _mm512_fmadd_ps(a0, bkj, c0[j]);
      if constexpr (V == 2) c1[j] = _mm512_fmadd_ps(a1, bkj, c1[j]);
    }
  }
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j) {
    _mm512_mask_storeu_ps(c + j * LDC, m0, c0[j]);
    if constexpr (V == 2) _mm512_mask_storeu_ps(c + 16 + j * LDC, m1, c1[j]);
  }
}

template <int V, int N, int K, int LDA, int BK, int BJ, int LDC, bool Accumulate>
inline void gemm_panel(const float* a, const float* b, float* c, __mmask16 m0,
                       __mmask16 m1) noexcept {
  constexpr int kNr = 12;
  int j0 = 0;
  for (; j0 + kNr <= N; j0 += kNr)
    gemm_block<V, kNr, K, LDA, BK, BJ, LDC, Accumulate>(a, b + j0 * BJ, c + j0 * LDC, m0, m1);
  if constexpr (N % kNr != 0)
    gemm_block<V, N % kNr, K, LDA, BK, BJ, LDC, Accumulate>(a, b + j0 * BJ, c + j0 * LDC, m0, m1);
}

constexpr __mmask16 lane_mask(int lanes) noexcept {
  return lanes >= 16 ? static_cast<__mmask16>(0xFFFF)
                     : (lanes <= 0 ? static_cast<__mmask16>(0)
                                   : static_cast<__mmask16>((1u << lanes) - 1u));
}

}  // namespace detail

template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, bool Accumulate>
inline void gemm(const float* a, const float* b, float* c) noexcept {
  for (int i0 = 0; i0 < M; i0 += 32) {
    const int rows = M - i0 < 32 ? M - i0 : 32;
    const __mmask16 m0 = detail::lane_mask(rows);
    const __mmask16 m1 = detail::lane_mask(rows - 16);
    if (rows > 16) {
      detail::gemm_panel<2, N, K, LDA, BK, BJ, LDC, Accumulate>(a + i0, b, c + i0, m0, m1);
    } else {
      detail::gemm_panel<1, N, K, LDA, BK, BJ, LDC, Accumulate>(a + i0, b, c + i0, m0, m1);
    }
  }
}

}  // namespace ccge::nn::kernels::avx512

#else

namespace ccge::nn::kernels::avx512 {
inline constexpr bool kAvailable = false;

// Declared so that callers can name it under `if constexpr (kAvailable)`; never instantiated.
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, bool Accumulate>
inline void gemm(const float*, const float*, float*) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
}  // namespace ccge::nn::kernels::avx512

#endif
