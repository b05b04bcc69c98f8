// The batched float path against double for the 256-unit shapes (the smaller ones are in
// test_mlp_batched_64.cpp).
#include "batched_float_check.hpp"

namespace {

using ccge::nn::Mlp;
using ccge::nn::ReLU;
using ccge::nn::Softplus;
using ccge::test::check_batched_float_against_double;

TEST(MlpBatched, FloatMatchesDoubleAt256Units) {
  check_batched_float_against_double<Mlp<float, 32, 256, 256, 2, ReLU, Softplus>,
                                     Mlp<double, 32, 256, 256, 2, ReLU, Softplus>, 64>(3);
  check_batched_float_against_double<Mlp<float, 20, 256, 256, 8, ReLU>,
                                     Mlp<double, 20, 256, 256, 8, ReLU>, 256>(7);
}

}  // namespace
