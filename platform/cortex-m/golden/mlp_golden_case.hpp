// The cross-target golden case: the same code runs on the host (gen_golden.cpp writes the
// values into a header) and on Cortex-M under QEMU (fw_mlp_golden.cpp compares against that
// header). It covers the RNG stream, forward at batch 1 and batch 4, backward (parameter and
// input gradients) and one AMSGrad-AdamW step of a 20-64-64-8 ReLU MLP.
#pragma once

#include <cstdint>
#include <cstring>

#include "ccge/nn/mlp.hpp"
#include "ccge/optim/adam.hpp"

namespace ccge::golden {

using Net = nn::Mlp<float, 20, 64, 64, 8, nn::ReLU>;
// Widths that reach every path of the batch-1 kernel: In % 4 != 0, 16- and 8-row blocks with
// column skips, and an output width (3) that falls back to Eigen.
using OddNet = nn::Mlp<float, 7, 24, 16, 3, nn::Tanh>;
inline constexpr int kBatch = 4;
inline constexpr std::uint64_t kSeed = 20261214;

enum Section : std::uint8_t {
  kRngBits = 0,        // raw xoshiro128++ words: must match bit for bit
  kRngNormal = 1,      // normal draws (portable_log): must match bit for bit
  kForward1 = 2,       // batch-1 output
  kForwardBatch = 3,   // batch-4 output
  kInputGradient = 4,  // dLoss/dInput, batch 4
  kParamGradient = 5,  // every parameter gradient
  kAdamParams = 6,     // every parameter after one AdamW (AMSGrad) step
  kForwardOdd = 7,     // batch-1 output of OddNet (the Cortex-M kernel's tail paths)
  kSectionCount = 8,
};

inline constexpr const char* kSectionNames[kSectionCount] = {
    "rng_bits",   "rng_normal", "forward_b1",   "forward_b4",
    "input_grad", "param_grad", "adamw_params", "forward_b1_odd"};

inline constexpr bool section_is_exact(std::uint8_t s) { return s <= kRngNormal; }

struct Case {
  Net net;
  Net::Gradient grad;
  Net::Workspace<1> ws1;
  Net::Workspace<kBatch> ws;
  optim::AdamFor<Net, true> opt{optim::AdamConfig::adamw(1e-3f)};
  OddNet odd;
  OddNet::Workspace<1> odd_ws;
};

// Calls sink(section, value) for every value, in a fixed order.
template <typename Sink>
void run_case(Case& c, Sink&& sink) {
  Rng rng(kSeed);
  for (int i = 0; i < 16; ++i) {
    const std::uint32_t bits = rng.next_u32();
    float as_float;
    std::memcpy(&as_float, &bits, sizeof as_float);
    sink(kRngBits, as_float);
  }
  for (int i = 0; i < 64; ++i) sink(kRngNormal, rng.normal());

  c.net.init(rng);
  for (int i = 0; i < Net::kInputs; ++i) c.ws1.input()(i) = rng.uniform(-1.0f, 1.0f);
  c.net.forward(c.ws1);
  for (int i = 0; i < Net::kOutputs; ++i) sink(kForward1, c.ws1.output()(i));

  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < Net::kInputs; ++i) c.ws.input()(i, j) = rng.uniform(-1.0f, 1.0f);
  c.net.forward(c.ws);
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < Net::kOutputs; ++i) sink(kForwardBatch, c.ws.output()(i, j));

  // loss = sum(w .* output), w drawn from the RNG.
  Net::OutputBatch<kBatch> d_out;
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < Net::kOutputs; ++i) d_out(i, j) = rng.normal();
  c.net.backward(c.ws, d_out, &c.grad, {.input_gradient = true});
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < Net::kInputs; ++i) sink(kInputGradient, c.ws.input_gradient()(i, j));
  for (int i = 0; i < Net::kParams; ++i) sink(kParamGradient, c.grad.data()[i]);

  c.opt.step(c.net.data(), c.grad.data());
  for (int i = 0; i < Net::kParams; ++i) sink(kAdamParams, c.net.data()[i]);

  c.odd.init(rng);
  for (int trial = 0; trial < 4; ++trial) {
    for (int i = 0; i < OddNet::kInputs; ++i) c.odd_ws.input()(i) = rng.uniform(-2.0f, 2.0f);
    c.odd.forward(c.odd_ws);
    for (int i = 0; i < OddNet::kOutputs; ++i) sink(kForwardOdd, c.odd_ws.output()(i));
  }
}

}  // namespace ccge::golden
