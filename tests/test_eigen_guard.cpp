// The no-heap guarantee must hold in Release: a heap allocation by Eigen traps even with
// NDEBUG, because ccge routes eigen_assert to a trap.
#include "ccge/eigen.hpp"

#include <gtest/gtest.h>

namespace {

#ifndef EIGEN_NO_MALLOC
#error "ccge/eigen.hpp must define EIGEN_NO_MALLOC"
#endif

int allocate_dynamic_matrix(int n) {
  Eigen::MatrixXf m(n, n);  // heap: must trap
  m.setOnes();
  return static_cast<int>(m.sum());
}

TEST(EigenGuardDeathTest, DynamicAllocationTrapsInEveryBuildType) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(allocate_dynamic_matrix(16), "");
}

TEST(EigenGuard, FixedSizeNeedsNoHeap) {
  Eigen::Matrix<float, 16, 16> m;
  m.setOnes();
  EXPECT_EQ(m.sum(), 256.0f);
}

}  // namespace
