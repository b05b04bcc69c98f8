// MLP forward at batch 1 and forward + backward + AdamW at batch 64/256, with FLOP rates set
// against the single-core fp32 peak measured in the same run (counters `gflops`,
// `pct_peak`, `floor_us` = time at peak, `x_floor` = time / floor).
//
// FLOP model (docs/benchmarks.md): a dense layer's forward is 2 * in * out * batch; its full
// backward (parameter and input gradients) is twice that. AdamW's element-wise work is not
// counted as FLOP (it is timed, though).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>

#include "calibrated_main.hpp"
#include "ccge/nn/mlp.hpp"
#include "ccge/optim/adam.hpp"
#include "peak_flops.hpp"

namespace {

using ccge::bench::machine_peak;

// The peak is measured again right after each benchmark (clock speeds drift on shared
// machines), and the larger of that and the start-up figure is the reference: a
// conservative percentage.
void set_flop_counters(benchmark::State& state, double flop_per_iteration) {
  const double peak = std::max(machine_peak().gflops, ccge::bench::measure_peak_flops(0.1).gflops);
  state.counters["gflops"] =
      benchmark::Counter(flop_per_iteration * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  // pct_peak = gflops / peak * 100, as a rate so that Google Benchmark divides by the time.
  state.counters["pct_peak"] = benchmark::Counter(flop_per_iteration * 1e-9 / peak * 100.0,
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_gflops"] = peak;
  state.counters["floor_us"] = flop_per_iteration / (peak * 1e9) * 1e6;
}

template <int Hidden>
using Net = ccge::nn::Mlp<float, 20, Hidden, Hidden, 8, ccge::nn::ReLU>;

template <int Hidden>
void BM_MlpForwardBatch1(benchmark::State& state) {
  using N = Net<Hidden>;
  auto net = std::make_unique<N>();
  auto ws = std::make_unique<typename N::template Workspace<1>>();
  ccge::Rng rng(1);
  net->init(rng);
  for (int i = 0; i < N::kInputs; ++i) ws->input()(i) = rng.normal();
  for (auto _ : state) {
    net->forward(*ws);
    benchmark::DoNotOptimize(ws->output().data());
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, 2.0 * N::kMacsPerSample);
}

template <int Hidden, int Batch>
struct TrainingSetup {
  using N = Net<Hidden>;
  N net;
  typename N::Gradient grad;
  typename N::template Workspace<Batch> ws;
  typename N::template OutputBatch<Batch> d_out;
  ccge::optim::AdamFor<N, true> opt{ccge::optim::AdamConfig::adamw(1e-4f)};
};

template <int Hidden, int Batch>
void BM_MlpForwardBackwardAdamW(benchmark::State& state) {
  auto s = std::make_unique<TrainingSetup<Hidden, Batch>>();
  using N = typename TrainingSetup<Hidden, Batch>::N;
  ccge::Rng rng(2);
  s->net.init(rng);
  for (int i = 0; i < s->ws.input().size(); ++i) s->ws.input().data()[i] = rng.normal();
  for (int i = 0; i < s->d_out.size(); ++i) s->d_out.data()[i] = 1e-3f * rng.normal();
  for (auto _ : state) {
    s->net.forward(s->ws);
    s->net.backward(s->ws, s->d_out, &s->grad, {.input_gradient = true});
    s->opt.step(s->net.data(), s->grad.data());
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, 3.0 * 2.0 * static_cast<double>(N::kMacsPerSample) * Batch);
}

BENCHMARK(BM_MlpForwardBatch1<64>)->Name("MlpForward/20-64-64-8/Batch1");
BENCHMARK(BM_MlpForwardBatch1<256>)->Name("MlpForward/20-256-256-8/Batch1");
BENCHMARK(BM_MlpForwardBackwardAdamW<64, 64>)->Name("MlpTrainStep/20-64-64-8/Batch64");
BENCHMARK(BM_MlpForwardBackwardAdamW<64, 256>)->Name("MlpTrainStep/20-64-64-8/Batch256");
BENCHMARK(BM_MlpForwardBackwardAdamW<256, 64>)->Name("MlpTrainStep/20-256-256-8/Batch64");
BENCHMARK(BM_MlpForwardBackwardAdamW<256, 256>)->Name("MlpTrainStep/20-256-256-8/Batch256");

}  // namespace

int main(int argc, char** argv) { return ccge::bench::run_calibrated_benchmarks(argc, argv); }
