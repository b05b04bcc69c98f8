// The batched products of an Mlp where the AVX-512 kernels do not apply (other hosts, double,
// Cortex-M): c (Rows x Cols) = op(a) op(b), or += it, all column-major, through Eigen's blocked
// GEMM (gebp) called directly.
//
// Why not Eigen's product expressions: for fixed sizes an expression instantiates, once per
// shape, the assignment, the coefficient-wise and matrix-vector fallbacks that its run-time
// checks might take, and the GEMM's driver; across the networks of a learner, a test or the
// tool that is most of the compile time. Here the GEMM's driver is instantiated once per scalar
// type and transpose combination, and the per-shape part is this small function. The
// computation is the one Eigen's fixed-size product performs: the shapes that Eigen sends to
// a matrix-vector or coefficient-wise product still go there, through the expression; the
// others are one block of the whole problem (mc = Rows, nc = Cols, kc = Depth), packed
// into arrays of compile-time size on this call's stack (where Eigen's fixed-size blocking
// object holds them too), the result zeroed first when overwriting: bit for bit what the
// expression computes.
#pragma once

#include "ccge/eigen.hpp"

namespace ccge::nn::kernels {

namespace detail {

// Eigen's blocking with caller-provided panels holding the whole product.
template <typename T>
class WholeProductBlocking : public Eigen::internal::level3_blocking<T, T> {
 public:
  WholeProductBlocking(T* block_a, T* block_b, Eigen::Index rows, Eigen::Index cols,
                       Eigen::Index depth) noexcept {
    this->m_blockA = block_a;
    this->m_blockB = block_b;
    this->m_mc = rows;
    this->m_nc = cols;
    this->m_kc = depth;
  }
};

// One instantiation per scalar and storage orders of the operands, for every shape.
template <typename T, int LhsOrder, int RhsOrder>
void gemm_accumulate(Eigen::Index rows, Eigen::Index cols, Eigen::Index depth, const T* a,
                     Eigen::Index lda, const T* b, Eigen::Index ldb, T* c, T* block_a,
                     T* block_b) noexcept {
  WholeProductBlocking<T> blocking(block_a, block_b, rows, cols, depth);
  Eigen::internal::general_matrix_matrix_product<Eigen::Index, T, LhsOrder, false, T, RhsOrder,
                                                 false, Eigen::ColMajor, 1>::run(rows, cols, depth,
                                                                                 a, lda, b, ldb, c,
                                                                                 1, rows, T(1),
                                                                                 blocking);
}

}  // namespace detail

// c (Rows x Cols) = op(a) op(b), or c += op(a) op(b) when accumulate; every matrix dense and
// column-major. op(a) is Rows x Depth: a itself, or (TransA) the transpose of the Depth x Rows
// matrix a; op(b) is Depth x Cols: b, or (TransB) the transpose of the Cols x Depth matrix b.
// Not inlined: the packed panels then live only while this call runs, so a pass through a
// network needs the stack of its largest product, not of several (the firmware's stack bound).
template <typename T, int Rows, int Cols, int Depth, bool TransA, bool TransB>
EIGEN_DONT_INLINE void gemm(const T* a, const T* b, T* c, bool accumulate) noexcept {
  using StoredA = Eigen::Matrix<T, TransA ? Depth : Rows, TransA ? Rows : Depth>;
  using StoredB = Eigen::Matrix<T, TransB ? Cols : Depth, TransB ? Depth : Cols>;
  const Eigen::Map<const StoredA> ma(a);
  const Eigen::Map<const StoredB> mb(b);
  Eigen::Map<Eigen::Matrix<T, Rows, Cols>> mc(c);
  // Eigen's choice for these sizes: a GEMM (and, in it, no fallback), or a matrix-vector or
  // coefficient-wise product through the expression.
  constexpr bool kGemm =
      static_cast<int>(Eigen::internal::product_type<Eigen::Matrix<T, Rows, Depth>,
                                                     Eigen::Matrix<T, Depth, Cols>>::value) ==
          static_cast<int>(Eigen::GemmProduct) &&
      Rows > 1 && Cols > 1 && Rows + Cols + Depth >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
  if constexpr (!kGemm) {
    const auto op_a = [&] {
      if constexpr (TransA) {
        return ma.transpose();
      } else {
        return ma;
      }
    }();
    const auto op_b = [&] {
      if constexpr (TransB) {
        return mb.transpose();
      } else {
        return mb;
      }
    }();
    if (accumulate) {
      mc.noalias() += op_a * op_b;
    } else {
      mc.noalias() = op_a * op_b;
    }
  } else {
    EIGEN_ALIGN_MAX T block_a[Rows * Depth];
    EIGEN_ALIGN_MAX T block_b[Depth * Cols];
    if (!accumulate) mc.setZero();
    detail::gemm_accumulate<T, TransA ? Eigen::RowMajor : Eigen::ColMajor,
                            TransB ? Eigen::RowMajor : Eigen::ColMajor>(
        Rows, Cols, Depth, a, TransA ? Depth : Rows, b, TransB ? Cols : Depth, c, block_a, block_b);
  }
}

}  // namespace ccge::nn::kernels
