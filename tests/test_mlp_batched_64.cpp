// The batched float path against double for the small and 64-unit shapes (the 256-unit ones
// are in test_mlp_batched_256.cpp).
#include "batched_float_check.hpp"

namespace {

using ccge::nn::Mlp;
using ccge::nn::ReLU;
using ccge::nn::Tanh;
using ccge::test::check_batched_float_against_double;

TEST(MlpBatched, FloatMatchesDoubleAt64Units) {
  check_batched_float_against_double<Mlp<float, 20, 64, 64, 8, ReLU>,
                                     Mlp<double, 20, 64, 64, 8, ReLU>, 64>(1);
  check_batched_float_against_double<Mlp<float, 26, 64, 64, 2, ReLU>,
                                     Mlp<double, 26, 64, 64, 2, ReLU>, 37>(2);
  check_batched_float_against_double<Mlp<float, 24, 64, 64, 2, ReLU>,
                                     Mlp<double, 24, 64, 64, 2, ReLU>, 64>(6);
}

TEST(MlpBatched, FloatMatchesDoubleAtOddShapes) {
  check_batched_float_against_double<Mlp<float, 20, 48, 33, 8, Tanh>,
                                     Mlp<double, 20, 48, 33, 8, Tanh>, 5>(4);
  check_batched_float_against_double<Mlp<float, 9, 16, 3, ReLU>, Mlp<double, 9, 16, 3, ReLU>, 2>(5);
}

}  // namespace
