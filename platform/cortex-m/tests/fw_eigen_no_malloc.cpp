// On the target too, a heap allocation by Eigen must trap (ccge/eigen.hpp routes eigen_assert
// to __builtin_trap, an undefined instruction: UsageFault, exit code 105), in this -DNDEBUG
// build where Eigen's own assert would be compiled out.
#include "ccge/eigen.hpp"
#include "ccge_fw/semihosting.h"

namespace {
volatile int g_size = 8;
}

int main() {
  Eigen::MatrixXf m(g_size, g_size);  // dynamic size: Eigen asks for heap -> trap
  m.setOnes();
  ccge_fw_write("fw_eigen_no_malloc: the allocation did not trap\n");
  return static_cast<int>(m.sum()) == 64 ? 1 : 2;
}
