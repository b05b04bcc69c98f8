// The main() of the FLOP-calibrated benchmark binaries (bench_core, bench_learner): flush
// subnormals as every training thread does (ccge_host/fp_env.hpp; without it the Adam moments
// of dead units decay into subnormals and a 64-wide training step slows down ~1.6x;
// CCGE_BENCH_SUBNORMALS=1 keeps them, to measure that effect), record the in-run peak and the
// ISA the including binary was built for, and run. Header-only on purpose: the build_isa
// macros must be those of the benchmark's translation unit, not of peak_flops.cpp, which has
// its own flags.
#pragma once

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "ccge_host/fp_env.hpp"
#include "peak_flops.hpp"

namespace ccge::bench {

inline int run_calibrated_benchmarks(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (std::getenv("CCGE_BENCH_SUBNORMALS") == nullptr) ccge::host::enable_flush_to_zero();
  const auto& peak = machine_peak();
  benchmark::AddCustomContext("peak_gflops", std::to_string(peak.gflops));
  benchmark::AddCustomContext("peak_isa", peak.isa);
  benchmark::AddCustomContext("peak_gflops_avx2", std::to_string(peak.gflops_avx2));
  benchmark::AddCustomContext("peak_gflops_avx512", std::to_string(peak.gflops_avx512));
#if defined(__AVX512F__)
  benchmark::AddCustomContext("build_isa", "avx512f");
#elif defined(__AVX2__) && defined(__FMA__)
  benchmark::AddCustomContext("build_isa", "avx2+fma");
#else
  benchmark::AddCustomContext("build_isa", "sse2");
#endif
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace ccge::bench
