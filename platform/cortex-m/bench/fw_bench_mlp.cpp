// Firmware benchmark: emulated instructions of one batch-1 forward pass (QEMU -icount, see
// instr_count.h) per multiply-accumulate, activations and bias included, for the policy
// sizes of docs/firmware.md. Prints one JSON object per line over semihosting. Instruction
// counts are exact and repeatable (not timings); cycles on hardware differ.
#include "ccge/nn/mlp.hpp"
#include "ccge_fw/instr_count.h"
#include "ccge_fw/semihosting.h"

namespace {

template <typename Net>
struct Bench {
  Net net;
  typename Net::template Workspace<1> ws;
};

template <typename Net>
void run(const char* name, Bench<Net>& b) {
  ccge::Rng rng(7);
  b.net.init(rng);
  for (int i = 0; i < Net::kInputs; ++i) b.ws.input()(i) = rng.uniform(-1.0f, 1.0f);
  b.net.forward(b.ws);  // warm-up (first-call effects are not part of the figure)
  constexpr int kRepeats = 8;
  std::uint32_t best = 0xffffffffu;
  for (int r = 0; r < kRepeats; ++r) {
    ccge_fw_count_start();
    b.net.forward(b.ws);
    const std::uint32_t n = ccge_fw_count_stop();
    best = n < best ? n : best;
  }
  float checksum = 0.0f;
  for (int i = 0; i < Net::kOutputs; ++i) checksum += b.ws.output()(i);
  ccge_fw_write("{\"name\": \"");
  ccge_fw_write(name);
  ccge_fw_write("\", \"instructions\": ");
  ccge_fw_write_u32(best);
  ccge_fw_write(", \"macs\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(Net::kMacsPerSample));
  ccge_fw_write(", \"instructions_per_mac\": ");
  ccge_fw_write_f32(static_cast<float>(best) / static_cast<float>(Net::kMacsPerSample), 3);
  ccge_fw_write(", \"output_checksum\": ");
  ccge_fw_write_f32(checksum, 5);
  ccge_fw_write("}\n");
}

Bench<ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>> g_relu64;
Bench<ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::Tanh>> g_tanh64;
Bench<ccge::nn::Mlp<float, 16, 64, 64, 4, ccge::nn::Tanh>> g_tanh16x64x4;
Bench<ccge::nn::Mlp<float, 20, 32, 32, 8, ccge::nn::ReLU>> g_relu32;

}  // namespace

int main() {
  run("forward_b1/20-64-64-8/relu", g_relu64);
  run("forward_b1/20-64-64-8/tanh", g_tanh64);
  run("forward_b1/16-64-64-4/tanh", g_tanh16x64x4);
  run("forward_b1/20-32-32-8/relu", g_relu32);
  return 0;
}
