// Eigen, configured for ccge. Every ccge header reaches Eigen through this file only.
//
// - eigen_assert is routed to CCGE_TRAP() in every build type. Eigen implements
//   EIGEN_NO_MALLOC with eigen_assert, and the default eigen_assert is compiled out by
//   NDEBUG: without this routing a Release build would allocate silently.
// - EIGEN_NO_MALLOC: any heap allocation by Eigen traps. Set CCGE_ALLOW_EIGEN_MALLOC before
//   including ccge to opt out (host tools only; never in core code paths).
// - EIGEN_NO_IO: no iostream in the freestanding core.
// - EIGEN_STACK_ALLOCATION_LIMIT 0: fixed-size objects may exceed 128 KB (a 256x256 float
//   matrix is 256 KB). Such objects live in caller-owned storage (static or an arena),
//   never on the stack; see docs/architecture.md.
// - -ffast-math and -ffinite-math-only are refused at compile time (below).
#pragma once

#if defined(EIGEN_WORLD_VERSION) && !defined(CCGE_EIGEN_CONFIGURED)
#error \
    "ccge: include ccge headers before any Eigen header, so that eigen_assert traps and EIGEN_NO_MALLOC holds in Release builds"
#endif
#define CCGE_EIGEN_CONFIGURED 1

// Non-finite observations, rewards, losses and gradients are detected and contained (counted,
// never written into weights). -ffinite-math-only (part of -ffast-math) lets the compiler
// assume they never occur and fold those checks away, so it is refused.
#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error \
    "ccge: do not build with -ffast-math or -ffinite-math-only: the checks for NaN and infinity would be compiled away"
#endif

#ifndef CCGE_TRAP
// A trap ends the program at once: SIGILL on the host, a HardFault on Cortex-M (the
// firmware fault handler reports it over semihosting).
#define CCGE_TRAP() __builtin_trap()
#endif

#ifndef eigen_assert
#define eigen_assert(x) ((x) ? static_cast<void>(0) : CCGE_TRAP())
#endif

#if !defined(CCGE_ALLOW_EIGEN_MALLOC) && !defined(EIGEN_NO_MALLOC)
#define EIGEN_NO_MALLOC
#endif
#ifndef EIGEN_NO_IO
#define EIGEN_NO_IO
#endif
#ifndef EIGEN_STACK_ALLOCATION_LIMIT
#define EIGEN_STACK_ALLOCATION_LIMIT 0
#endif

#include <Eigen/Core>
