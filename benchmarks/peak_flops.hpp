// Calibration kernel: the single-core fp32 peak of this machine, measured in the same run as
// the benchmarks it is compared with (the machines are shared and differ from run to run).
//
// Twelve independent accumulation chains (acc += a * b) keep both FMA pipes full. (An
// acc = acc * a + b form with a register barrier per iteration measures only ~75 GFLOP/s with
// AVX-512 on this machine class, against ~200 for this form: a calibration must never
// under-state the peak.) Each ISA
// variant is compiled with its own target attribute and run only if the CPU has it, so the
// figure is the machine's peak, whatever flags the rest of the binary was built with.
#pragma once

#include <cstdint>
#include <string>

namespace ccge::bench {

struct PeakFlops {
  double gflops = 0.0;  // best over the ISA variants the CPU supports
  std::string isa;      // which variant reached it
  double gflops_avx2 = 0.0, gflops_avx512 = 0.0, gflops_sse = 0.0;
};

// CPU time of the calling thread, in seconds (CLOCK_THREAD_CPUTIME_ID).
double thread_cpu_seconds();

// Measures for about `seconds` of thread CPU time per variant. Thread-compatible, not thread-safe.
PeakFlops measure_peak_flops(double seconds = 0.2);

// The peak measured once per process (on first use).
const PeakFlops& machine_peak();

}  // namespace ccge::bench
