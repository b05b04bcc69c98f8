#!/usr/bin/env bash
# Runs the benchmarks and writes their results as JSON under benchmarks/results/:
#   host-<date>.json       Google Benchmark output of bench_core (-O3 -march=native build)
#   host-learner-<date>.json  bench_learner: SAC / CCGE updates, the rollout decision, the
#                          replay store, SAC on Pendulum end to end (same build)
#   firmware-<date>.json   instruction counts per multiply-accumulate on Cortex-M7 and M4
#                          (QEMU -icount) plus flash/RAM of the firmware images
# Usage: scripts/bench.sh [extra Google Benchmark flags]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p benchmarks/results
stamp=$(date -u +%Y%m%dT%H%M%SZ)

cmake --preset release-native >/dev/null
cmake --build --preset release-native -j "$(nproc)" --target bench_core bench_learner
./build/release-native/benchmarks/bench_core --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_min_time=0.3 \
  --benchmark_out="benchmarks/results/host-$stamp.json" --benchmark_out_format=json "$@"
# 4-6 minutes; the end-to-end Pendulum run alone is 3 x ~1.6 s per repetition.
./build/release-native/benchmarks/bench_learner --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_min_time=0.3 \
  --benchmark_out="benchmarks/results/host-learner-$stamp.json" --benchmark_out_format=json "$@"

fw_json="benchmarks/results/firmware-$stamp.json"
{
  echo "{"
  echo "  \"commit\": \"$(git rev-parse --short HEAD 2>/dev/null || echo unknown)\","
  first=1
  for cpu in cortex-m7 cortex-m4; do
    cmake --preset "$cpu" >/dev/null
    cmake --build --preset "$cpu" --target fw_bench_mlp fw_mlp_golden >/dev/null
    machine=$([ "$cpu" = cortex-m7 ] && echo mps2-an500 || echo mps2-an386)
    dir="build/$cpu/platform/cortex-m/tests"
    lines=$(qemu-system-arm -M "$machine" -nographic -monitor none -serial null \
      -semihosting-config enable=on,target=native -icount shift=0,align=off,sleep=off \
      -kernel "$dir/fw_bench_mlp.elf" 2>&1 | grep '^{' | paste -sd, -)
    read -r text data bss _ < <(tail -n 1 "$dir/fw_mlp_golden.size.txt")
    [ $first -eq 1 ] || echo ","
    first=0
    printf '  "%s": {"forward": [%s],\n    "fw_mlp_golden_size": {"text": %s, "data": %s, "bss": %s}}' \
      "$cpu" "$lines" "$text" "$data" "$bss"
  done
  echo
  echo "}"
} > "$fw_json"
cat "$fw_json"
echo "results: benchmarks/results/host-$stamp.json benchmarks/results/host-learner-$stamp.json $fw_json"
