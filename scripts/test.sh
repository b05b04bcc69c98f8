#!/usr/bin/env bash
# Sets up, builds and runs every test: host Release -march=native, host ASan+UBSan (clang; the
# portable build: no -march, so the kernels' portable paths), ThreadSanitizer (the lock-free
# runtime tests), the libFuzzer targets of the loaders (their committed inputs, then a bounded
# run each), and the firmware tests for Cortex-M7 and Cortex-M4 under QEMU. Also checks
# formatting. Exits non-zero on any failure. Usage: scripts/test.sh [preset...] (default:
# those; `release`, the portable optimised build, runs the same tests: scripts/test.sh release)
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh --tests

presets=("$@")
# release-native runs the tests through the SIMD kernels of this machine (AVX-512 where the CPU has it), asan
# through the portable ones.
if [ ${#presets[@]} -eq 0 ]; then presets=(release-native asan tsan fuzz cortex-m7 cortex-m4); fi

bash scripts/check-format.sh

for p in "${presets[@]}"; do
  echo "=== $p: configure, build, test"
  cmake --preset "$p" >/dev/null
  cmake --build --preset "$p" -j "$(nproc)"
  ctest --preset "$p" -j "$(nproc)"
done
echo "=== all tests passed: ${presets[*]}"
