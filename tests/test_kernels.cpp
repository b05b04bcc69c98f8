// The hand-written kernels against plain loops in double, over shapes that reach every tail
// path (rows not a multiple of 16/32, columns not a multiple of 12, K of 1). The AVX-512 GEMM
// is compiled only with -march=native on an AVX-512 machine (preset release-native); elsewhere
// its tests are skipped and the Eigen path runs instead (covered by the MLP tests, and by the
// EigenGemm tests here against loops and against Eigen's own product expression).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ccge/nn/kernels/eigen_gemm.hpp"
#include "ccge/nn/kernels/gemm_avx512.hpp"
#include "ccge/nn/kernels/matvec.hpp"
#include "ccge/rng.hpp"

namespace {

// Relu: the kernel's fused max(0, .) (only where kMatvecFusesRelu says it exists; elsewhere
// the call is the plain product and the check is skipped).
template <int Out, int In, bool Relu = false>
void check_matvec() {
  if constexpr (!Relu || ccge::nn::kernels::kMatvecFusesRelu<float, Out, In>) {
    alignas(64) float w[Out * In], b[Out], x[In], y[Out];
    ccge::Rng rng(Out * 131 + In);
    for (float& v : w) v = rng.normal();
    for (float& v : b) v = rng.normal();
    for (float& v : x) v = rng.normal();
    ccge::nn::kernels::matvec_bias<float, Out, In, Relu>(w, b, x, y);
    for (int i = 0; i < Out; ++i) {
      double s = b[i];
      for (int k = 0; k < In; ++k) s += double(w[i + k * Out]) * x[k];
      if (Relu && s < 0) s = 0;
      EXPECT_NEAR(y[i], s, 1e-5 * (1 + std::abs(s)))
          << Out << "x" << In << (Relu ? " relu" : "") << " row " << i;
    }
  }
}

template <int Out, int In>
void check_matvec_both() {
  check_matvec<Out, In, false>();
  check_matvec<Out, In, true>();
}

TEST(Matvec, MatchesLoops) {
  check_matvec_both<1, 1>();
  check_matvec_both<3, 7>();
  check_matvec_both<8, 64>();
  check_matvec_both<8, 20>();  // a partial block of 16 inputs in the 8-output kernel
  check_matvec_both<8, 2>();
  check_matvec_both<8, 7>();  // odd: no 8-output kernel
  check_matvec_both<16, 7>();
  check_matvec_both<24, 7>();
  check_matvec_both<48, 9>();
  check_matvec_both<64, 20>();
  check_matvec_both<64, 64>();
  check_matvec_both<80, 5>();  // one 64-row block and a 16-row rest
  check_matvec_both<256, 20>();
  check_matvec_both<33, 9>();
}

#if defined(__AVX512F__)
TEST(Matvec, FusesReluWhereTheKernelExists) {
  EXPECT_TRUE((ccge::nn::kernels::kMatvecFusesRelu<float, 64, 20>));
  EXPECT_TRUE((ccge::nn::kernels::kMatvecFusesRelu<float, 8, 64>));
  EXPECT_FALSE((ccge::nn::kernels::kMatvecFusesRelu<float, 8, 7>));
  EXPECT_FALSE((ccge::nn::kernels::kMatvecFusesRelu<double, 64, 64>));
}
#endif

// Two columns at once: each column against the loops (and so against the batch-1 kernel).
template <int Out, int In, bool Relu = false>
void check_matvec2() {
  if constexpr (!Relu || ccge::nn::kernels::kMatvecFusesRelu<float, Out, In>) {
    alignas(64) static float w[Out * In], b[Out], x[2 * In], y[2 * Out];
    ccge::Rng rng(Out * 137 + In);
    for (float& v : w) v = rng.normal();
    for (float& v : b) v = rng.normal();
    for (float& v : x) v = rng.normal();
    ccge::nn::kernels::matvec2_bias<float, Out, In, Relu>(w, b, x, y);
    for (int c = 0; c < 2; ++c)
      for (int i = 0; i < Out; ++i) {
        double s = b[i];
        for (int k = 0; k < In; ++k) s += double(w[i + k * Out]) * x[c * In + k];
        if (Relu && s < 0) s = 0;
        EXPECT_NEAR(y[c * Out + i], s, 1e-5 * (1 + std::abs(s)))
            << Out << "x" << In << (Relu ? " relu" : "") << " column " << c << " row " << i;
      }
  }
}

template <int Out, int In>
void check_matvec2_both() {
  check_matvec2<Out, In, false>();
  check_matvec2<Out, In, true>();
}

TEST(Matvec, TwoColumnsMatchLoops) {
  check_matvec2_both<1, 1>();
  check_matvec2_both<2, 64>();
  check_matvec2_both<3, 7>();
  check_matvec2_both<8, 64>();
  check_matvec2_both<8, 20>();
  check_matvec2_both<64, 28>();
  check_matvec2_both<64, 64>();
  check_matvec2_both<33, 9>();
  check_matvec2_both<256, 256>();
}

#if defined(__AVX512F__)
using ccge::nn::kernels::avx512::Epilogue;

// C(M x N) = epilogue(A(M x K) * B) with B(k, j) = b[k * BK + j * BJ], against loops in double.
// RowMajorA: A given row-major (gemm_transposed_a), else column-major (gemm).
template <int M, int N, int K, bool TransposedB, Epilogue E, bool RowMajorA = false>
void check_gemm() {
  constexpr int BK = TransposedB ? N : 1;
  constexpr int BJ = TransposedB ? 1 : K;
  alignas(64) static float a[M * K], b[K * N], c[M * N], aux[M * N];
  alignas(64) static float pack[ccge::nn::kernels::avx512::pack_floats(K)];
  static double want[M * N];
  ccge::Rng rng(M * 1000 + N * 10 + K);
  for (float& v : a) v = rng.normal();
  for (float& v : b) v = rng.normal();
  for (float& v : aux) v = rng.normal();    // a bias (first M) or a mask source
  for (float& v : pack) v = std::nanf("");  // stale scratch must not leak into the result
  for (int i = 0; i < M * N; ++i) {
    c[i] = rng.normal();
    want[i] = E == Epilogue::Accumulate ? c[i] : 0.0;
  }
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) {
      double& w = want[i + j * M];
      for (int k = 0; k < K; ++k) {
        const double aik = RowMajorA ? a[k + i * K] : a[i + k * M];
        w += aik * b[k * BK + j * BJ];
      }
      if (E == Epilogue::Bias || E == Epilogue::BiasReLU) w += aux[i];
      if (E == Epilogue::ColumnBias) w += aux[j];
      if (E == Epilogue::BiasReLU) w = w > 0.0 ? w : 0.0;
      if (E == Epilogue::ReLUMask && !(aux[i + j * M] > 0.0f)) w = 0.0;
    }
  if constexpr (RowMajorA) {
    ccge::nn::kernels::avx512::gemm_transposed_a<M, N, K, K, BK, BJ, M, E>(a, b, c, aux, pack);
  } else {
    ccge::nn::kernels::avx512::gemm<M, N, K, M, BK, BJ, M, E>(a, b, c, aux, pack);
  }
  for (int i = 0; i < M * N; ++i)
    ASSERT_NEAR(c[i], want[i], 1e-4 * (1 + std::abs(want[i])))
        << M << "x" << N << "x" << K << " epilogue " << int(E) << " element " << i;
}

TEST(GemmAvx512, MatchesLoopsOnEveryTail) {
  check_gemm<1, 1, 1, false, Epilogue::Overwrite>();
  check_gemm<5, 11, 3, false, Epilogue::Accumulate>();
  check_gemm<16, 12, 8, true, Epilogue::Overwrite>();
  check_gemm<17, 13, 5, true, Epilogue::Accumulate>();
  check_gemm<20, 64, 64, false, Epilogue::Overwrite>();
  check_gemm<33, 25, 7, false, Epilogue::Accumulate>();
  check_gemm<64, 20, 64, true, Epilogue::Overwrite>();
  check_gemm<8, 64, 64, false, Epilogue::Accumulate>();
  check_gemm<64, 64, 64, false, Epilogue::Accumulate>();
}

TEST(GemmAvx512, FusedEpiloguesMatchLoops) {
  check_gemm<1, 3, 2, false, Epilogue::Bias>();
  check_gemm<20, 13, 7, false, Epilogue::BiasReLU>();
  check_gemm<64, 64, 20, false, Epilogue::BiasReLU>();
  check_gemm<8, 25, 64, false, Epilogue::Bias>();
  check_gemm<33, 12, 9, false, Epilogue::ReLUMask>();
  check_gemm<64, 64, 8, false, Epilogue::ReLUMask>();
  check_gemm<20, 13, 7, true, Epilogue::ColumnBias>();
  check_gemm<64, 8, 64, true, Epilogue::ColumnBias>();
}

// Leading dimension 256 with K >= 64: the panels are copied into the scratch first.
TEST(GemmAvx512, PackedPanelsMatchLoops) {
  static_assert(ccge::nn::kernels::avx512::packs_a(256, 64));
  static_assert(!ccge::nn::kernels::avx512::packs_a(64, 64));
  check_gemm<256, 13, 64, false, Epilogue::BiasReLU>();
  check_gemm<256, 20, 256, true, Epilogue::Overwrite>();
  check_gemm<256, 12, 64, true, Epilogue::Accumulate>();
  check_gemm<256, 7, 80, false, Epilogue::ReLUMask>();
}

// A row-major, transposed in registers while packing (the input-gradient product).
TEST(GemmAvx512, TransposedPanelsMatchLoops) {
  check_gemm<32, 5, 16, false, Epilogue::Overwrite, true>();
  check_gemm<64, 64, 64, false, Epilogue::ReLUMask, true>();
  check_gemm<96, 25, 48, false, Epilogue::Overwrite, true>();
  check_gemm<256, 13, 256, false, Epilogue::ReLUMask, true>();
  check_gemm<64, 8, 64, true, Epilogue::ColumnBias, true>();
  check_gemm<128, 2, 128, true, Epilogue::ColumnBias, true>();
}

template <int M, int N>
void check_transpose() {
  alignas(64) static float src[M * N], dst[N * M], before[N * M];
  ccge::Rng rng(M * 100 + N);
  for (float& v : src) v = rng.normal();
  for (int accumulate = 0; accumulate < 2; ++accumulate) {
    for (int i = 0; i < N * M; ++i) before[i] = dst[i] = rng.normal();
    ccge::nn::kernels::avx512::transpose<M, N>(src, dst, accumulate != 0);
    for (int i = 0; i < M; ++i)
      for (int j = 0; j < N; ++j) {
        const float want = accumulate ? before[j + i * N] + src[i + j * M] : src[i + j * M];
        ASSERT_EQ(dst[j + i * N], want) << M << "x" << N << " (" << i << ", " << j << ")";
      }
  }
}

TEST(GemmAvx512, TransposeMatchesLoops) {
  check_transpose<1, 1>();
  check_transpose<64, 8>();
  check_transpose<64, 2>();
  check_transpose<37, 20>();
  check_transpose<256, 24>();
  check_transpose<17, 33>();
}

// The products Mlp computes transposed (docs/benchmarks.md: narrow outputs and inputs) must
// give the direct product's bits, not just its values: the summation order per element is the
// same (bias or zero first, then k in order), so a learning run does not change with the path.
template <int Out, int In, int Batch>
void check_transposed_products_are_bit_identical() {
  namespace k = ccge::nn::kernels::avx512;
  // Every result is one of Out x Batch, Out x In or In x Batch; every pack is 32 x one of them.
  constexpr int kLargest = std::max({Out * Batch, Out * In, In * Batch});
  alignas(64) static float w[Out * In], bias[Out], x[In * Batch], dz[Out * Batch];
  alignas(64) static float direct[kLargest], via[kLargest], scratch[kLargest], wt[In * Out];
  alignas(64) static float pack[k::pack_floats(std::max({Out, In, Batch}))];
  ccge::Rng rng(Out * 7 + In * 3 + Batch);
  for (float& v : w) v = rng.normal();
  for (float& v : bias) v = rng.normal();
  for (float& v : x) v = rng.normal();
  for (float& v : dz) v = rng.normal();
  // Forward: y = W x + bias against y^T = x^T W^T + bias per column.
  if constexpr (k::supports_transposed_a(Batch, In)) {
    k::gemm<Out, Batch, In, Out, 1, In, Out, Epilogue::Bias>(w, x, direct, bias, pack);
    k::gemm_transposed_a<Batch, Out, In, In, Out, 1, Batch, Epilogue::ColumnBias>(x, w, scratch,
                                                                                  bias, pack);
    k::transpose<Batch, Out>(scratch, via, false);
    for (int i = 0; i < Out * Batch; ++i) ASSERT_EQ(via[i], direct[i]) << "forward " << i;
  }
  // Weight gradient: gw = dz x^T against gw^T = x dz^T.
  k::gemm<Out, In, Batch, Out, In, 1, Out, Epilogue::Overwrite>(dz, x, direct, nullptr, pack);
  k::gemm<In, Out, Batch, In, Out, 1, In, Epilogue::Overwrite>(x, dz, scratch, nullptr, pack);
  k::transpose<In, Out>(scratch, via, false);
  for (int i = 0; i < Out * In; ++i) ASSERT_EQ(via[i], direct[i]) << "weight gradient " << i;
  // Input gradient: dx = W^T dz (W^T copied column-major) against dx^T = dz^T W.
  for (int o = 0; o < Out; ++o)
    for (int i = 0; i < In; ++i) wt[i + o * In] = w[o + i * Out];
  k::gemm<In, Batch, Out, In, 1, Out, In, Epilogue::Overwrite>(wt, dz, direct, nullptr, pack);
  if constexpr (k::supports_transposed_a(Batch, Out)) {
    k::gemm_transposed_a<Batch, In, Out, Out, 1, Out, Batch, Epilogue::Overwrite>(dz, w, scratch,
                                                                                  nullptr, pack);
    k::transpose<Batch, In>(scratch, via, false);
    for (int i = 0; i < In * Batch; ++i) ASSERT_EQ(via[i], direct[i]) << "input gradient " << i;
  }
}

TEST(GemmAvx512, TransposedProductsAreBitIdentical) {
  check_transposed_products_are_bit_identical<8, 64, 64>();
  check_transposed_products_are_bit_identical<2, 64, 128>();
  check_transposed_products_are_bit_identical<8, 256, 256>();
  check_transposed_products_are_bit_identical<64, 20, 64>();  // the input gradient of 20 inputs
  check_transposed_products_are_bit_identical<64, 24, 256>();
}

TEST(GemmAvx512, RowSumsMatchLoops) {
  alignas(64) static float x[37 * 29], out[37];
  ccge::Rng rng(5);
  for (float& v : x) v = rng.normal();
  for (int accumulate = 0; accumulate < 2; ++accumulate) {
    double want[37];
    for (int i = 0; i < 37; ++i) {
      out[i] = rng.normal();
      want[i] = accumulate ? out[i] : 0.0;
      for (int j = 0; j < 29; ++j) want[i] += x[i + j * 37];
    }
    ccge::nn::kernels::avx512::row_sums<37, 29>(x, out, accumulate != 0);
    for (int i = 0; i < 37; ++i) ASSERT_NEAR(out[i], want[i], 1e-4 * (1 + std::abs(want[i])));
  }
}
// The weight gradient with its bias gradient (the row sums of A) in one pass must give the
// bits of gemm() followed by row_sums(), packed (leading dimension 256, K >= 64) or not, with
// K a multiple of four or not, overwriting or accumulating.
template <int M, int N, int K, bool TransposedB, Epilogue E>
void check_gemm_and_row_sums() {
  namespace k = ccge::nn::kernels::avx512;
  constexpr int BK = TransposedB ? N : 1;
  constexpr int BJ = TransposedB ? 1 : K;
  alignas(64) static float a[M * K], b[K * N], c_want[M * N], c_got[M * N], s_want[M], s_got[M];
  alignas(64) static float pack[k::pack_floats(K)];
  ccge::Rng rng(M * 31 + N * 7 + K);
  for (float& v : a) v = rng.normal();
  for (float& v : b) v = rng.normal();
  for (int accumulate = 0; accumulate < 2; ++accumulate) {
    for (int i = 0; i < M * N; ++i) c_want[i] = c_got[i] = rng.normal();
    for (int i = 0; i < M; ++i) s_want[i] = s_got[i] = rng.normal();
    for (float& v : pack) v = std::nanf("");
    k::gemm<M, N, K, M, BK, BJ, M, E>(a, b, c_want, nullptr, pack);
    k::row_sums<M, K>(a, s_want, accumulate != 0);
    for (float& v : pack) v = std::nanf("");
    k::gemm_and_row_sums<M, N, K, BK, BJ, E>(a, b, c_got, pack, s_got, accumulate != 0);
    for (int i = 0; i < M * N; ++i)
      ASSERT_EQ(c_got[i], c_want[i]) << M << "x" << N << "x" << K << " product " << i;
    for (int i = 0; i < M; ++i)
      ASSERT_EQ(s_got[i], s_want[i])
          << M << "x" << N << "x" << K << " sum " << i << " accumulate " << accumulate;
  }
}

TEST(GemmAvx512, WeightAndBiasGradientInOnePassAreBitIdentical) {
  static_assert(ccge::nn::kernels::avx512::packs_a(256, 256));
  check_gemm_and_row_sums<256, 20, 256, true, Epilogue::Overwrite>();  // the 20-input layer
  check_gemm_and_row_sums<256, 256, 256, true, Epilogue::Accumulate>();
  check_gemm_and_row_sums<256, 13, 70, false, Epilogue::Overwrite>();  // K % 4 != 0
  check_gemm_and_row_sums<512, 9, 67, true, Epilogue::Accumulate>();
  check_gemm_and_row_sums<37, 29, 45, true, Epilogue::Overwrite>();  // not packed: two passes
  check_gemm_and_row_sums<64, 64, 64, true, Epilogue::Accumulate>();
}
#else
TEST(GemmAvx512, MatchesLoopsOnEveryTail) {
  GTEST_SKIP() << "built without AVX-512 (the release-native preset on an AVX-512 machine runs it)";
}
TEST(GemmAvx512, FusedEpiloguesMatchLoops) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, PackedPanelsMatchLoops) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, TransposedPanelsMatchLoops) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, RowSumsMatchLoops) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, TransposeMatchesLoops) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, TransposedProductsAreBitIdentical) { GTEST_SKIP() << "built without AVX-512"; }
TEST(GemmAvx512, WeightAndBiasGradientInOnePassAreBitIdentical) {
  GTEST_SKIP() << "built without AVX-512";
}
#endif

// kernels::gemm (the Mlp's products off AVX-512) against loops in double, overwriting and
// accumulating, and against Eigen's product expression on the same operands bit for bit.
template <typename T, int Rows, int Cols, int Depth, bool TransA, bool TransB>
void check_eigen_gemm() {
  static T a[Rows * Depth], b[Depth * Cols], c[Rows * Cols], start[Rows * Cols];
  ccge::Rng rng(Rows * 1009 + Cols * 31 + Depth + (TransA ? 7 : 0) + (TransB ? 3 : 0));
  for (T& v : a) v = static_cast<T>(rng.normal());
  for (T& v : b) v = static_cast<T>(rng.normal());
  for (T& v : start) v = static_cast<T>(rng.normal());
  // op(a)(i, k) and op(b)(k, j), a and b column-major as stored.
  const auto op_a = [&](int i, int k) { return TransA ? a[k + i * Depth] : a[i + k * Rows]; };
  const auto op_b = [&](int k, int j) { return TransB ? b[j + k * Cols] : b[k + j * Depth]; };
  using StoredA = Eigen::Matrix<T, TransA ? Depth : Rows, TransA ? Rows : Depth>;
  using StoredB = Eigen::Matrix<T, TransB ? Cols : Depth, TransB ? Depth : Cols>;
  const Eigen::Map<const StoredA> ma(a);
  const Eigen::Map<const StoredB> mb(b);
  static Eigen::Matrix<T, Rows, Cols> expression;
  for (const bool accumulate : {false, true}) {
    std::copy(start, start + Rows * Cols, c);
    ccge::nn::kernels::gemm<T, Rows, Cols, Depth, TransA, TransB>(a, b, c, accumulate);
    for (int j = 0; j < Cols; ++j)
      for (int i = 0; i < Rows; ++i) {
        double want = accumulate ? double(start[i + j * Rows]) : 0.0;
        for (int k = 0; k < Depth; ++k) want += double(op_a(i, k)) * double(op_b(k, j));
        ASSERT_NEAR(c[i + j * Rows], want, 1e-4 * (1 + std::abs(want)))
            << Rows << "x" << Cols << "x" << Depth << " trans " << TransA << TransB
            << (accumulate ? " accumulate" : " overwrite") << " element " << i << "," << j;
      }
    expression = Eigen::Map<const Eigen::Matrix<T, Rows, Cols>>(start);
    const auto product = [&](const auto& x, const auto& y) {
      if (accumulate) {
        expression.noalias() += x * y;
      } else {
        expression.noalias() = x * y;
      }
    };
    if constexpr (TransA && TransB) {
      product(ma.transpose(), mb.transpose());
    } else if constexpr (TransA) {
      product(ma.transpose(), mb);
    } else if constexpr (TransB) {
      product(ma, mb.transpose());
    } else {
      product(ma, mb);
    }
    for (int i = 0; i < Rows * Cols; ++i)
      ASSERT_EQ(c[i], expression.data()[i])
          << Rows << "x" << Cols << "x" << Depth << " trans " << TransA << TransB
          << (accumulate ? " accumulate" : " overwrite") << " element " << i;
  }
}

// The Mlp's shapes: forward W x (64 x Batch x 20), weight gradient dz x^T, input gradient W^T dz
// and its 4-row tail, in float and double.
TEST(EigenGemm, MatchesLoopsAndTheExpressionOnTheGemmPath) {
  check_eigen_gemm<float, 64, 64, 20, false, false>();
  check_eigen_gemm<float, 64, 20, 64, false, true>();
  check_eigen_gemm<float, 20, 37, 64, true, false>();
  check_eigen_gemm<float, 4, 256, 128, true, false>();
  check_eigen_gemm<double, 33, 5, 48, false, false>();
  check_eigen_gemm<double, 48, 20, 5, false, true>();
  check_eigen_gemm<double, 24, 64, 64, true, true>();
  check_eigen_gemm<float, 128, 128, 256, false, true>();
}

// Shapes Eigen sends to a matrix-vector, outer or coefficient-wise product: the expression.
TEST(EigenGemm, MatchesLoopsAndTheExpressionOnItsFallbacks) {
  check_eigen_gemm<float, 1, 64, 37, false, true>();  // one row: matrix-vector
  check_eigen_gemm<float, 20, 1, 64, true, false>();  // one column: matrix-vector
  check_eigen_gemm<float, 3, 16, 1, false, true>();   // depth 1: outer product
  check_eigen_gemm<double, 5, 4, 3, false, false>();  // small: coefficient-wise
  check_eigen_gemm<float, 16, 3, 2, true, false>();   // small depth
}

}  // namespace
