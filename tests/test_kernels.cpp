// The hand-written kernels against plain loops in double, over shapes that reach every tail
// path (rows not a multiple of 16/32, columns not a multiple of 12, K of 1). The AVX-512 GEMM
// is compiled only with -march=native on an AVX-512 machine (preset release-native); elsewhere
// its tests are skipped and the Eigen path runs instead (covered by the MLP tests).
#include <gtest/gtest.h>

#include <cmath>

#include "ccge/nn/kernels/gemm_avx512.hpp"
#include "ccge/nn/kernels/matvec.hpp"
#include "ccge/rng.hpp"

namespace {

template <int Out, int In>
void check_matvec() {
  alignas(64) float w[Out * In], b[Out], x[In], y[Out];
  ccge::Rng rng(Out * 131 + In);
  for (float& v : w) v = rng.normal();
  for (float& v : b) v = rng.normal();
  for (float& v : x) v = rng.normal();
  ccge::nn::kernels::matvec_bias<float, Out, In>(w, b, x, y);
  for (int i = 0; i < Out; ++i) {
    double s = b[i];
    for (int k = 0; k < In; ++k) s += double(w[i + k * Out]) * x[k];
    EXPECT_NEAR(y[i], s, 1e-5 * (1 + std::abs(s))) << Out << "x" << In << " row " << i;
  }
}

TEST(Matvec, MatchesLoops) {
  check_matvec<1, 1>();
  check_matvec<3, 7>();
  check_matvec<8, 64>();
  check_matvec<24, 7>();
  check_matvec<64, 20>();
  check_matvec<64, 64>();
  check_matvec<33, 9>();
}

// Two columns at once: each column against the loops (and so against the batch-1 kernel).
template <int Out, int In>
void check_matvec2() {
  alignas(64) float w[Out * In], b[Out], x[2 * In], y[2 * Out];
  ccge::Rng rng(Out * 137 + In);
  for (float& v : w) v = rng.normal();
  for (float& v : b) v = rng.normal();
  for (float& v : x) v = rng.normal();
  ccge::nn::kernels::matvec2_bias<float, Out, In>(w, b, x, y);
  for (int c = 0; c < 2; ++c)
    for (int i = 0; i < Out; ++i) {
      double s = b[i];
      for (int k = 0; k < In; ++k) s += double(w[i + k * Out]) * x[c * In + k];
      EXPECT_NEAR(y[c * Out + i], s, 1e-5 * (1 + std::abs(s)))
          << Out << "x" << In << " column " << c << " row " << i;
    }
}

TEST(Matvec, TwoColumnsMatchLoops) {
  check_matvec2<1, 1>();
  check_matvec2<2, 64>();
  check_matvec2<3, 7>();
  check_matvec2<8, 64>();
  check_matvec2<64, 28>();
  check_matvec2<64, 64>();
  check_matvec2<33, 9>();
  check_matvec2<256, 256>();
}

#if defined(__AVX512F__)
// C(M x N) (+)= A(M x K) * B with B(k, j) = b[k * BK + j * BJ].
template <int M, int N, int K, bool Transposed, bool Accumulate>
void check_gemm() {
  constexpr int BK = Transposed ? N : 1;
  constexpr int BJ = Transposed ? 1 : K;
  alignas(64) static float a[M * K], b[K * N], c[M * N];
  double want[M * N];
  ccge::Rng rng(M * 1000 + N * 10 + K);
  for (float& v : a) v = rng.normal();
  for (float& v : b) v = rng.normal();
  for (int i = 0; i < M * N; ++i) {
    c[i] = rng.normal();
    want[i] = Accumulate ? c[i] : 0.0;
  }
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j)
      for (int k = 0; k < K; ++k) want[i + j * M] += double(a[i + k * M]) * b[k * BK + j * BJ];
  ccge::nn::kernels::avx512::gemm<M, N, K, M, BK, BJ, M, Accumulate>(a, b, c);
  for (int i = 0; i < M * N; ++i)
    ASSERT_NEAR(c[i], want[i], 1e-4 * (1 + std::abs(want[i])))
        << M << "x" << N << "x" << K << " element " << i;
}

TEST(GemmAvx512, MatchesLoopsOnEveryTail) {
  check_gemm<1, 1, 1, false, false>();
  check_gemm<5, 11, 3, false, true>();
  check_gemm<16, 12, 8, true, false>();
  check_gemm<17, 13, 5, true, true>();
  check_gemm<20, 64, 64, false, false>();
  check_gemm<33, 25, 7, false, true>();
  check_gemm<64, 20, 64, true, false>();
  check_gemm<8, 64, 64, false, true>();
  check_gemm<64, 64, 64, false, true>();
}
#else
TEST(GemmAvx512, MatchesLoopsOnEveryTail) {
  GTEST_SKIP() << "built without AVX-512 (the release-native preset on an AVX-512 machine runs it)";
}
#endif

}  // namespace
