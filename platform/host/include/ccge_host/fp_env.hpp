// Floating-point environment of host threads that train.
//
// Adam's first moment of a parameter whose gradient stays zero (a dead ReLU unit) decays by
// beta1 each step and reaches the subnormal range within ~700 steps; x86 cores handle
// subnormal operands in microcode, ~100x slower. Measured: a 20-64-64-8 training step at
// batch 64 takes 37 us with subnormals against 23 us with them flushed (docs/benchmarks.md).
// Flushing them to zero changes nothing a learner can see (they are below 1.2e-38), so every
// host thread that trains calls this once. Cortex-M FPUs handle subnormals at full speed.
#pragma once

#if defined(__SSE__)
#include <immintrin.h>
#endif

namespace ccge::host {

// Sets flush-to-zero and denormals-are-zero for the calling thread (x86: MXCSR bits 15, 6).
// Returns false where the target has no such control (the call is then a no-op).
inline bool enable_flush_to_zero() noexcept {
#if defined(__SSE__)
  _mm_setcsr(_mm_getcsr() | 0x8040u);
  return true;
#else
  return false;
#endif
}

}  // namespace ccge::host
