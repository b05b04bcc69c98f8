// The smallest useful firmware: a 20-64-64-8 ReLU policy doing batch-1 inference. Its size
// (fw_policy.size.txt) is the flash and RAM a flight controller pays for ccge's inference
// path: weights (23.6 KB of float parameters) and workspace in RAM, code in flash.
// Real firmware would load the weights with ccge::nn::load() from flash or a parameter blob;
// here they come from the RNG so that the image is self-contained.
#include <cmath>

#include "ccge/nn/mlp.hpp"
#include "ccge_fw/semihosting.h"

namespace {
using Policy = ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>;
Policy g_policy;
Policy::Workspace<1> g_ws;
}  // namespace

int main() {
  ccge::Rng rng(1);
  g_policy.init(rng);
  for (int i = 0; i < Policy::kInputs; ++i) g_ws.input()(i) = rng.uniform(-1.0f, 1.0f);
  g_policy.forward(g_ws);
  for (int i = 0; i < Policy::kOutputs; ++i) {
    if (!std::isfinite(g_ws.output()(i))) return 1;
  }
  ccge_fw_write("fw_policy: ok\n");
  return 0;
}
