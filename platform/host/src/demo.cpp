#include "demo.hpp"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "ccge/nn/mlp.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/optim/adam.hpp"
#include "ccge_host/file_io.hpp"
#include "ccge_host/fp_env.hpp"

namespace ccge::host {

namespace {

// Fit f(x, y) = sin(x) cos(y) on [-pi, pi]^2: smooth, non-trivial, known exactly.
using Net = nn::Mlp<float, 2, 64, 64, 1, nn::Tanh>;
constexpr int kBatch = 64;

struct Trainer {
  Net net;
  Net::Gradient grad;
  Net::Workspace<kBatch> ws;
  optim::AdamFor<Net, true> opt;
};

float target(float x, float y) { return std::sin(x) * std::cos(y); }

// Mean squared error over a fixed 41 x 41 grid (the held-out evaluation).
float grid_mse(const Net& net, Net::Workspace<1>& ws) {
  constexpr int kGrid = 41;
  constexpr float kPi = 3.14159265f;
  float sum = 0.0f;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const float x = -kPi + 2.0f * kPi * static_cast<float>(i) / (kGrid - 1);
      const float y = -kPi + 2.0f * kPi * static_cast<float>(j) / (kGrid - 1);
      ws.input()(0) = x;
      ws.input()(1) = y;
      net.forward(ws);
      const float e = ws.output()(0) - target(x, y);
      sum += e * e;
    }
  return sum / (kGrid * kGrid);
}

}  // namespace

int run_demo(const DemoOptions& o) {
  const optim::AdamConfig config = optim::AdamConfig::adamw(o.lr, 1e-4f);
  if (o.steps < 1 || !config.valid()) {
    std::fprintf(stderr, "ccge demo: invalid options (steps must be >= 1, lr in (0, 1000))\n");
    return 2;
  }
  ::mkdir(o.out_dir.c_str(), 0755);

  enable_flush_to_zero();
  auto t = std::make_unique<Trainer>();  // construction: the only allocation
  t->opt.set_config(config);
  auto eval_ws = std::make_unique<Net::Workspace<1>>();
  Rng rng(o.seed);
  t->net.init(rng);

  std::printf(
      "ccge demo: fitting sin(x)cos(y) with a %d-64-64-%d tanh MLP (%d parameters), "
      "AdamW lr %g, batch %d, %d steps\n",
      Net::kInputs, Net::kOutputs, Net::kLogicalParams, static_cast<double>(o.lr), kBatch, o.steps);
  std::printf("%8s %12s\n", "step", "grid MSE");
  std::printf("%8d %12.6f\n", 0, static_cast<double>(grid_mse(t->net, *eval_ws)));

  const auto start = std::chrono::steady_clock::now();
  Net::OutputBatch<kBatch> err;
  constexpr float kPi = 3.14159265f;
  for (int step = 1; step <= o.steps; ++step) {
    for (int j = 0; j < kBatch; ++j) {
      const float x = rng.uniform(-kPi, kPi), y = rng.uniform(-kPi, kPi);
      t->ws.input()(0, j) = x;
      t->ws.input()(1, j) = y;
      err(0, j) = target(x, y);
    }
    t->net.forward(t->ws);
    err = t->ws.output() - err;
    t->net.backward(t->ws, (2.0f / kBatch) * err, &t->grad);
    t->opt.step(t->net.data(), t->grad.data());
    if (step % (o.steps / 10 > 0 ? o.steps / 10 : 1) == 0)
      std::printf("%8d %12.6f\n", step, static_cast<double>(grid_mse(t->net, *eval_ws)));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const float final_mse = grid_mse(t->net, *eval_ws);
  std::printf(
      "trained %d steps in %.2f s (%.0f updates/s); final grid MSE %.6f; "
      "rejected non-finite steps: %u\n",
      o.steps, seconds, o.steps / seconds, static_cast<double>(final_mse), t->opt.rejected_steps());

  // Save, then read back and check the round trip.
  std::vector<std::uint8_t> blob(nn::serialized_size<Net>());
  nn::save(t->net, blob.data(), blob.size());
  const std::string path = o.out_dir + "/demo-net.bin";
  if (std::string err_msg = write_file_atomic(path, blob.data(), blob.size()); !err_msg.empty()) {
    std::fprintf(stderr, "ccge demo: %s\n", err_msg.c_str());
    return 1;
  }
  std::vector<std::uint8_t> back;
  auto reloaded = std::make_unique<Net>();
  if (std::string err_msg = read_file(path, back, std::uint64_t{1} << 26); !err_msg.empty()) {
    std::fprintf(stderr, "ccge demo: %s\n", err_msg.c_str());
    return 1;
  }
  if (const nn::LoadError e = nn::load(*reloaded, back.data(), back.size());
      e != nn::LoadError::Ok) {
    std::fprintf(stderr, "ccge demo: reloading %s failed: %s\n", path.c_str(), nn::describe(e));
    return 1;
  }
  std::printf("network written to %s (%zu bytes) and reloaded: grid MSE %.6f\n", path.c_str(),
              blob.size(), static_cast<double>(grid_mse(*reloaded, *eval_ws)));
  return 0;
}

}  // namespace ccge::host
