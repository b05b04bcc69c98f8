#include "peak_flops.hpp"

#include <immintrin.h>

#include <time.h>

namespace ccge::bench {
namespace {

// Runs `iterations` rounds of 12 FMA chains; returns FLOP performed. Timed in thread CPU
// time, as Google Benchmark times the benchmarks it is compared with: when another process
// shares the core, wall time would count its time slices and under-state the peak (measured:
// 136 instead of 211 GFLOP/s with a second job on the core, which inflated every percentage).
template <typename Kernel>
double time_kernel(Kernel kernel, double seconds) {
  std::int64_t iterations = 1 << 14;
  for (;;) {
    const double t0 = thread_cpu_seconds();
    const double flop = kernel(iterations);
    const double dt = thread_cpu_seconds() - t0;
    if (dt > seconds) return flop / dt * 1e-9;
    iterations *= 2;
  }
}

__attribute__((target("avx512f"))) double fma_avx512(std::int64_t n) {
  __m512 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm512_set1_ps(1.0f + 1e-3f * static_cast<float>(i));
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (std::int64_t k = 0; k < n; ++k) {
#pragma GCC unroll 12
    for (int i = 0; i < 12; ++i) acc[i] = _mm512_fmadd_ps(a, b, acc[i]);
  }
  __m512 s = acc[0];
  for (int i = 1; i < 12; ++i) s = _mm512_add_ps(s, acc[i]);
  alignas(64) float out[16];
  _mm512_store_ps(out, s);
  volatile float sink = out[0];
  (void)sink;
  return static_cast<double>(n) * 12 * 16 * 2;
}

__attribute__((target("avx2,fma"))) double fma_avx2(std::int64_t n) {
  __m256 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm256_set1_ps(1.0f + 1e-3f * static_cast<float>(i));
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (std::int64_t k = 0; k < n; ++k) {
#pragma GCC unroll 12
    for (int i = 0; i < 12; ++i) acc[i] = _mm256_fmadd_ps(a, b, acc[i]);
  }
  __m256 s = acc[0];
  for (int i = 1; i < 12; ++i) s = _mm256_add_ps(s, acc[i]);
  alignas(32) float out[8];
  _mm256_store_ps(out, s);
  volatile float sink = out[0];
  (void)sink;
  return static_cast<double>(n) * 12 * 8 * 2;
}

// SSE2 has no FMA: a multiply and an add per element. (This file is compiled with
// -ffp-contract=off so that -march=native cannot turn them into FMAs.)
double mul_add_sse(std::int64_t n) {
  __m128 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm_set1_ps(1.0f + 1e-3f * static_cast<float>(i));
  const __m128 a = _mm_set1_ps(0.999999f), b = _mm_set1_ps(1e-7f);
  for (std::int64_t k = 0; k < n; ++k) {
#pragma GCC unroll 12
    for (int i = 0; i < 12; ++i) acc[i] = _mm_add_ps(_mm_mul_ps(acc[i], a), b);
  }
  __m128 s = acc[0];
  for (int i = 1; i < 12; ++i) s = _mm_add_ps(s, acc[i]);
  volatile float sink = _mm_cvtss_f32(s);
  (void)sink;
  return static_cast<double>(n) * 12 * 4 * 2;
}

}  // namespace

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

PeakFlops measure_peak_flops(double seconds) {
  // Noise (the other core, the hypervisor) only ever lowers a measurement: keep the best of
  // several short runs.
  auto best_of = [seconds](auto kernel) {
    double best = 0.0;
    for (int r = 0; r < 5; ++r) {
      const double g = time_kernel(kernel, seconds / 5);
      best = g > best ? g : best;
    }
    return best;
  };
  PeakFlops p;
  p.gflops_sse = best_of(mul_add_sse);
  p.gflops = p.gflops_sse;
  p.isa = "sse2";
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    p.gflops_avx2 = best_of(fma_avx2);
    if (p.gflops_avx2 > p.gflops) {
      p.gflops = p.gflops_avx2;
      p.isa = "avx2+fma";
    }
  }
  if (__builtin_cpu_supports("avx512f")) {
    p.gflops_avx512 = best_of(fma_avx512);
    if (p.gflops_avx512 > p.gflops) {
      p.gflops = p.gflops_avx512;
      p.isa = "avx512f";
    }
  }
  return p;
}

const PeakFlops& machine_peak() {
  static const PeakFlops peak = measure_peak_flops();
  return peak;
}

}  // namespace ccge::bench
