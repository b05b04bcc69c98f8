#!/usr/bin/env bash
# The runtime's latency and throughput benchmark (docs/runtime.md), tracked over time:
# runs bench_control_latency (free-running and paced at 1, 4 and 8 kHz; two-core and single-core;
# learner idle and busy; 10^5 steps each unless STEPS is set), appends the result to
# benchmarks/history/control_latency.jsonl, compares it with the previous runs (figures worse
# by more than 10% are flagged) and draws the histograms and the history to docs/runtime/.
#   scripts/bench_runtime.sh                 # about 12 minutes
#   STEPS=1000000 RATES=1000 MODE=two-core LEARNER=busy scripts/bench_runtime.sh   # 10^6 at 1 kHz
# Run it on a quiet machine: the control thread asks for SCHED_FIFO (granted to root or with
# an RLIMIT_RTPRIO allowance; otherwise it runs at normal priority and the JSON says so).
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${STEPS:-100000}
rates=${RATES:-"0 1000 4000 8000"}
mode=${MODE:-both}
learner=${LEARNER:-both}
history=benchmarks/history/control_latency.jsonl
cmake --preset release-native >/dev/null
cmake --build --preset release-native --target bench_control_latency >/dev/null
args=()
for r in $rates; do args+=(--rate "$r"); done
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
git diff --quiet HEAD 2>/dev/null || commit="$commit+dirty"
mkdir -p "$(dirname "$history")"
./build/release-native/benchmarks/bench_control_latency --steps "$steps" "${args[@]}" \
  --mode "$mode" --learner "$learner" --rt-priority 80 --commit "$commit" \
  --history "$history" >/dev/null
/usr/bin/python3 scripts/bench_history.py compare "$history"
/usr/bin/python3 scripts/bench_history.py plot "$history" docs/runtime
