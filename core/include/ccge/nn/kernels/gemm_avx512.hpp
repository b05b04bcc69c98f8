// Register-blocked single-precision GEMM for AVX-512, for the fixed sizes of the batched
// forward, weight-gradient and input-gradient products (docs/benchmarks.md has the measured
// effect):
//   C(M x N) = epilogue(A(M x K) * B(K x N))
// with A column-major (A(i, k) = a[i + k * LDA]), B addressed by compile-time strides
// (B(k, j) = b[k * BK + j * BJ], so B may be a matrix or the transpose of one) and C
// column-major (C(i, j) = c[i + j * LDC]). A 32 x 12 block of C stays in 24 zmm registers while
// K streams past: per k, two loads of A, twelve broadcasts of B and 24 FMAs. Rows beyond M are
// masked (masked loads do not fault), so any M works; N is split into blocks of 12 plus one
// narrower tail block.
//
// The epilogue is fused into the block's first and last touch of C, so that the layer code
// makes no separate pass over it:
//   Overwrite   C = A B
//   Accumulate  C += A B
//   Bias        C = A B + bias (bias: M values, one per row, in `aux`)
//   ColumnBias  C = A B + bias (bias: N values, one per column, in `aux`: the forward product
//               computed transposed, C = (W X)^T with one sample per row)
//   BiasReLU    C = max(A B + bias, 0)
//   ReLUMask    C = A B where aux(i, j) > 0, else 0 (aux: M x N with leading dimension LDC;
//               the ReLU derivative of the layer whose output aux is)
//
// Packing: when A's leading dimension is a multiple of 256 floats (1 KB), consecutive k of a
// 32-row panel fall into the same few L1 sets and evict each other; the panel is then first
// copied into `pack` (32 * K floats, caller-owned, 64-byte aligned) and read from there. Smaller
// strides keep the panel in L1 as it is and are not copied.
#pragma once

#include <cstdint>

namespace ccge::nn::kernels::avx512 {

enum class Epilogue : std::uint8_t { Overwrite, Accumulate, Bias, BiasReLU, ReLUMask, ColumnBias };

// Whether gemm<..., LDA, ...> with this K copies A's panels, i.e. needs `pack`.
constexpr bool packs_a(int lda, int k) noexcept { return lda % 256 == 0 && k >= 64; }
// Whether gemm_transposed_a supports M x K (it transposes A in 16 x 16 register blocks while
// packing, so whole panels and whole blocks only).
constexpr bool supports_transposed_a(int m, int k) noexcept {
  return m >= 32 && m % 32 == 0 && k >= 16 && k % 16 == 0;
}
// Floats of `pack` such a product needs.
constexpr int pack_floats(int k) noexcept { return 32 * k; }

}  // namespace ccge::nn::kernels::avx512

#if defined(__AVX512F__)
#include <immintrin.h>

namespace ccge::nn::kernels::avx512 {

inline constexpr bool kAvailable = true;

namespace detail {

// One block of V (1 or 2) x 16 rows and NR columns.
template <int V, int NR, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm_block(const float* a, const float* b, float* c, const float* aux, __mmask16 m0,
                       __mmask16 m1) noexcept {
  __m512 c0[NR], c1[NR];
  if constexpr (E == Epilogue::Bias || E == Epilogue::BiasReLU) {
    const __m512 bias0 = _mm512_maskz_loadu_ps(m0, aux);
    __m512 bias1 = _mm512_setzero_ps();
    if constexpr (V == 2) bias1 = _mm512_maskz_loadu_ps(m1, aux + 16);
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      c0[j] = bias0;
      c1[j] = bias1;
    }
  } else if constexpr (E == Epilogue::ColumnBias) {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      c0[j] = _mm512_set1_ps(aux[j]);
      c1[j] = c0[j];
    }
  } else {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      if constexpr (E == Epilogue::Accumulate) {
        c0[j] = _mm512_maskz_loadu_ps(m0, c + j * LDC);
        if constexpr (V == 2) c1[j] = _mm512_maskz_loadu_ps(m1, c + 16 + j * LDC);
      } else {
        c0[j] = _mm512_setzero_ps();
        if constexpr (V == 2) c1[j] = _mm512_setzero_ps();
      }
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
  const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j) {
    if constexpr (E == Epilogue::BiasReLU) {
      c0[j] = _mm512_max_ps(c0[j], zero);
      if constexpr (V == 2) c1[j] = _mm512_max_ps(c1[j], zero);
    } else if constexpr (E == Epilogue::ReLUMask) {
      const __mmask16 keep0 =
          _mm512_mask_cmp_ps_mask(m0, _mm512_maskz_loadu_ps(m0, aux + j * LDC), zero, _CMP_GT_OQ);
      c0[j] = _mm512_maskz_mov_ps(keep0, c0[j]);
      if constexpr (V == 2) {
        const __mmask16 keep1 = _mm512_mask_cmp_ps_mask(
            m1, _mm512_maskz_loadu_ps(m1, aux + 16 + j * LDC), zero, _CMP_GT_OQ);
        c1[j] = _mm512_maskz_mov_ps(keep1, c1[j]);
      }
    }
    _mm512_mask_storeu_ps(c + j * LDC, m0, c0[j]);
    if constexpr (V == 2) _mm512_mask_storeu_ps(c + 16 + j * LDC, m1, c1[j]);
  }
}

// aux_step: how far aux moves per column of C (LDC for ReLUMask, 0 for a bias).
template <int V, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm_panel(const float* a, const float* b, float* c, const float* aux, __mmask16 m0,
                       __mmask16 m1) noexcept {
  constexpr int kNr = 12;
  constexpr int kAuxStep = E == Epilogue::ReLUMask ? LDC : (E == Epilogue::ColumnBias ? 1 : 0);
  int j0 = 0;
  for (; j0 + kNr <= N; j0 += kNr)
    gemm_block<V, kNr, K, LDA, BK, BJ, LDC, E>(a, b + j0 * BJ, c + j0 * LDC, aux + j0 * kAuxStep,
                                               m0, m1);
  if constexpr (N % kNr != 0)
    gemm_block<V, N % kNr, K, LDA, BK, BJ, LDC, E>(a, b + j0 * BJ, c + j0 * LDC,
                                                   aux + j0 * kAuxStep, m0, m1);
}

constexpr __mmask16 lane_mask(int lanes) noexcept {
  return lanes >= 16 ? static_cast<__mmask16>(0xFFFF)
                     : (lanes <= 0 ? static_cast<__mmask16>(0)
                                   : static_cast<__mmask16>((1u << lanes) - 1u));
}

// pack[k * 32 + r] = A(i0 + r, k) for the panel's rows (masked rows stay unread). With
// kRowSums, also sums[r] (+)= sum_k A(i0 + r, k) from the same registers, in row_sums' order
// (four partial sums by k mod 4, the rest into the first, then (s0 + s1) + (s2 + s3), then
// + sums when accumulating), so that the sums are row_sums' bits; masked rows untouched.
template <int K, int LDA, bool kRowSums = false>
inline void pack_panel(const float* a, float* pack, __mmask16 m0, __mmask16 m1,
                       float* sums = nullptr, bool accumulate = false) noexcept {
  __m512 lo[4], hi[4];
  for (int r = 0; r < 4; ++r) lo[r] = hi[r] = _mm512_setzero_ps();
  auto copy = [&](int k, int r) {  // r: which partial sum (a constant once unrolled)
    const __m512 v0 = _mm512_maskz_loadu_ps(m0, a + k * LDA);
    const __m512 v1 = _mm512_maskz_loadu_ps(m1, a + 16 + k * LDA);
    _mm512_store_ps(pack + k * 32, v0);
    _mm512_store_ps(pack + k * 32 + 16, v1);
    if constexpr (kRowSums) {
      lo[r] = _mm512_add_ps(lo[r], v0);
      hi[r] = _mm512_add_ps(hi[r], v1);
    }
  };
  constexpr int kWhole = K - K % 4;  // k in groups of four, then the rest into the first sum
  for (int k = 0; k < kWhole; k += 4) {
#pragma GCC unroll 4
    for (int r = 0; r < 4; ++r) copy(k + r, r);
  }
  for (int k = kWhole; k < K; ++k) copy(k, 0);
  if constexpr (kRowSums) {
    __m512 sum0 = _mm512_add_ps(_mm512_add_ps(lo[0], lo[1]), _mm512_add_ps(lo[2], lo[3]));
    __m512 sum1 = _mm512_add_ps(_mm512_add_ps(hi[0], hi[1]), _mm512_add_ps(hi[2], hi[3]));
    if (accumulate) {
      sum0 = _mm512_add_ps(sum0, _mm512_maskz_loadu_ps(m0, sums));
      sum1 = _mm512_add_ps(sum1, _mm512_maskz_loadu_ps(m1, sums + 16));
    }
    _mm512_mask_storeu_ps(sums, m0, sum0);
    _mm512_mask_storeu_ps(sums + 16, m1, sum1);
  }
}

// Transposes 16 rows of 16 floats in registers: on return r[k] holds element k of each row.
[[gnu::always_inline]] inline void transpose16x16(__m512 r[16]) noexcept {
  __m512 t[16], u[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    u[i + 0] = _mm512_shuffle_ps(t[i + 0], t[i + 2], 0x44);
    u[i + 1] = _mm512_shuffle_ps(t[i + 0], t[i + 2], 0xEE);
    u[i + 2] = _mm512_shuffle_ps(t[i + 1], t[i + 3], 0x44);
    u[i + 3] = _mm512_shuffle_ps(t[i + 1], t[i + 3], 0xEE);
  }
  for (int h = 0; h < 16; h += 8) {
    for (int i = 0; i < 4; ++i) {
      t[h + i] = _mm512_shuffle_f32x4(u[h + i], u[h + 4 + i], 0x88);
      t[h + 4 + i] = _mm512_shuffle_f32x4(u[h + i], u[h + 4 + i], 0xDD);
    }
  }
  for (int i = 0; i < 8; ++i) {
    r[i] = _mm512_shuffle_f32x4(t[i], t[8 + i], 0x88);
    r[8 + i] = _mm512_shuffle_f32x4(t[i], t[8 + i], 0xDD);
  }
}

// pack[k * 32 + r] = A(i0 + r, k) where A is stored row-major: A(i, k) = a[k + i * LDA].
template <int K, int LDA>
inline void pack_transposed_panel(const float* a, float* pack) noexcept {
  __m512 r[16];
  for (int half = 0; half < 2; ++half) {
    for (int k0 = 0; k0 < K; k0 += 16) {
#pragma GCC unroll 16
      for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(a + (half * 16 + i) * LDA + k0);
      transpose16x16(r);
#pragma GCC unroll 16
      for (int k = 0; k < 16; ++k) _mm512_store_ps(pack + (k0 + k) * 32 + half * 16, r[k]);
    }
  }
}

}  // namespace detail

// The same product with A given row-major (A(i, k) = a[k + i * LDA]: a weight matrix read as
// its transpose, for the input gradient), transposed panel by panel into `pack` (always
// needed: pack_floats(K) floats, 64-byte aligned). Only for supports_transposed_a(M, K).
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm_transposed_a(const float* a, const float* b, float* c, const float* aux,
                              float* pack) noexcept {
  static_assert(supports_transposed_a(M, K), "whole 32-row panels and 16-wide blocks of K only");
  static_assert(E != Epilogue::Bias && E != Epilogue::BiasReLU,
                "no bias per row of C here (the transposed forward takes ColumnBias)");
  constexpr int kAuxRowStep = E == Epilogue::ReLUMask ? 1 : 0;
  for (int i0 = 0; i0 < M; i0 += 32) {
    detail::pack_transposed_panel<K, LDA>(a + i0 * LDA, pack);
    detail::gemm_panel<2, N, K, 32, BK, BJ, LDC, E>(
        pack, b, c + i0, aux == nullptr ? nullptr : aux + i0 * kAuxRowStep, 0xFFFF, 0xFFFF);
  }
}

namespace detail {

// gemm's panel loop. kRowSums (packed panels only): also the row sums of A into `sums`, taken
// while its panels are copied (pack_panel).
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E, bool kRowSums>
inline void gemm_rows(const float* a, const float* b, float* c, const float* aux, float* pack,
                      float* sums, bool accumulate_sums) noexcept {
  constexpr bool kPack = packs_a(LDA, K);
  static_assert(kPack || !kRowSums, "the row sums are taken from the panel copies");
  constexpr int kAuxRowStep =
      E == Epilogue::Overwrite || E == Epilogue::Accumulate || E == Epilogue::ColumnBias ? 0 : 1;
  for (int i0 = 0; i0 < M; i0 += 32) {
    const int rows = M - i0 < 32 ? M - i0 : 32;
    const __mmask16 m0 = lane_mask(rows);
    const __mmask16 m1 = lane_mask(rows - 16);
    const float* panel_aux = aux == nullptr ? nullptr : aux + i0 * kAuxRowStep;
    if constexpr (kPack) {
      pack_panel<K, LDA, kRowSums>(a + i0, pack, m0, m1, kRowSums ? sums + i0 : nullptr,
                                   accumulate_sums);
      if (rows > 16) {
        gemm_panel<2, N, K, 32, BK, BJ, LDC, E>(pack, b, c + i0, panel_aux, m0, m1);
      } else {
        gemm_panel<1, N, K, 32, BK, BJ, LDC, E>(pack, b, c + i0, panel_aux, m0, m1);
      }
    } else if (rows > 16) {
      gemm_panel<2, N, K, LDA, BK, BJ, LDC, E>(a + i0, b, c + i0, panel_aux, m0, m1);
    } else {
      gemm_panel<1, N, K, LDA, BK, BJ, LDC, E>(a + i0, b, c + i0, panel_aux, m0, m1);
    }
  }
}

}  // namespace detail

// `aux`: the bias (Bias, BiasReLU) or the mask source (ReLUMask), else unused. `pack`: scratch
// of pack_floats(K) floats when packs_a(LDA, K), else unused (may be null).
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm(const float* a, const float* b, float* c, const float* aux = nullptr,
                 float* pack = nullptr) noexcept {
  detail::gemm_rows<M, N, K, LDA, BK, BJ, LDC, E, false>(a, b, c, aux, pack, nullptr, false);
}

// out(i) (+)= sum_j x(i, j) for column-major x (M x N, leading dimension M): the bias gradient.
// Four column streams at a time, so that the additions do not wait on each other.
template <int M, int N>
inline void row_sums(const float* x, float* out, bool accumulate) noexcept {
  for (int i0 = 0; i0 < M; i0 += 16) {
    const __mmask16 m = detail::lane_mask(M - i0);
    __m512 s0 = _mm512_setzero_ps(), s1 = s0, s2 = s0, s3 = s0;
    int j = 0;
    for (; j + 4 <= N; j += 4) {
      s0 = _mm512_add_ps(s0, _mm512_maskz_loadu_ps(m, x + i0 + (j + 0) * M));
      s1 = _mm512_add_ps(s1, _mm512_maskz_loadu_ps(m, x + i0 + (j + 1) * M));
      s2 = _mm512_add_ps(s2, _mm512_maskz_loadu_ps(m, x + i0 + (j + 2) * M));
      s3 = _mm512_add_ps(s3, _mm512_maskz_loadu_ps(m, x + i0 + (j + 3) * M));
    }
    for (; j < N; ++j) s0 = _mm512_add_ps(s0, _mm512_maskz_loadu_ps(m, x + i0 + j * M));
    __m512 sum = _mm512_add_ps(_mm512_add_ps(s0, s1), _mm512_add_ps(s2, s3));
    if (accumulate) sum = _mm512_add_ps(sum, _mm512_maskz_loadu_ps(m, out + i0));
    _mm512_mask_storeu_ps(out + i0, m, sum);
  }
}

// gemm<M, N, K, M, BK, BJ, M, E> (E: Overwrite or Accumulate), and also
// row_sums<M, K>(a, sums, accumulate_sums): the weight gradient dz x^T with the bias gradient,
// the row sums of dz. Where gemm copies A's panels, the sums are taken in the same pass, from
// the registers of the copy, instead of a second pass over A (in the 20-256-256-8 batch-256
// training step the two separate passes took 4.6 and 7.0 us, docs/benchmarks.md); they are summed
// in row_sums' order, so the bits are the same either way.
template <int M, int N, int K, int BK, int BJ, Epilogue E>
inline void gemm_and_row_sums(const float* a, const float* b, float* c, float* pack, float* sums,
                              bool accumulate_sums) noexcept {
  static_assert(E == Epilogue::Overwrite || E == Epilogue::Accumulate,
                "no auxiliary input here: the products with a bias or a mask take gemm()");
  if constexpr (packs_a(M, K)) {
    detail::gemm_rows<M, N, K, M, BK, BJ, M, E, true>(a, b, c, nullptr, pack, sums,
                                                      accumulate_sums);
  } else {
    gemm<M, N, K, M, BK, BJ, M, E>(a, b, c, nullptr, pack);
    row_sums<M, K>(a, sums, accumulate_sums);
  }
}

// dst (N x M, leading dimension N) = src^T, or += with `accumulate`, for column-major src
// (M x N, leading dimension M): the products computed transposed (a narrow output as
// C = (W X)^T, or the input gradient of a narrow input) are turned back into the layout of the
// rest of the network. 16 x 16 blocks through registers, masked at the edges.
template <int M, int N>
inline void transpose(const float* src, float* dst, bool accumulate) noexcept {
  for (int i0 = 0; i0 < M; i0 += 16) {
    const __mmask16 rows = detail::lane_mask(M - i0);
    for (int j0 = 0; j0 < N; j0 += 16) {
      const int cols = N - j0 < 16 ? N - j0 : 16;
      const __mmask16 col_mask = detail::lane_mask(cols);
      __m512 r[16];
#pragma GCC unroll 16
      for (int j = 0; j < 16; ++j)
        r[j] =
            j < cols ? _mm512_maskz_loadu_ps(rows, src + i0 + (j0 + j) * M) : _mm512_setzero_ps();
      detail::transpose16x16(r);
      const int rows_left = M - i0 < 16 ? M - i0 : 16;
#pragma GCC unroll 16
      for (int i = 0; i < 16; ++i) {
        if (i >= rows_left) break;
        float* out = dst + j0 + (i0 + i) * N;
        __m512 v = r[i];
        if (accumulate) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(col_mask, out));
        _mm512_mask_storeu_ps(out, col_mask, v);
      }
    }
  }
}

}  // namespace ccge::nn::kernels::avx512

#else

namespace ccge::nn::kernels::avx512 {
inline constexpr bool kAvailable = false;

// Declared so that callers can name it under `if constexpr (kAvailable)`; never instantiated.
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm(const float*, const float*, float*, const float* = nullptr,
                 float* = nullptr) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
template <int M, int N, int K, int LDA, int BK, int BJ, int LDC, Epilogue E>
inline void gemm_transposed_a(const float*, const float*, float*, const float*, float*) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
template <int M, int N>
inline void row_sums(const float*, float*, bool) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
template <int M, int N, int K, int BK, int BJ, Epilogue E>
inline void gemm_and_row_sums(const float*, const float*, float*, float*, float*, bool) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
template <int M, int N>
inline void transpose(const float*, float*, bool) noexcept {
  static_assert(M < 0, "no AVX-512 on this target: check kernels::avx512::kAvailable first");
}
}  // namespace ccge::nn::kernels::avx512

#endif
