#!/usr/bin/env bash
# Reproduces docs/results.md: CCGE (explicit and implicit uncertainty) and SAC on
# QuadX-Waypoints with the PID oracle (sparse reward), SEEDS seeds each, STEPS environment steps,
# two runs at a time (one per core), then each final policy on 100 evaluation episodes beside
# the oracle (ccge eval; final_eval.json in each run directory), each best policy (the best
# evaluation's) on 100 episodes that did not choose it (best_eval.json), and the plot.
#   scripts/results_waypoints.sh [OUT_DIR] [STEPS] [SEEDS]
# Defaults: results/waypoints, 500000 steps, 5 seeds. With `ccge train`'s Waypoints defaults
# (128-128 networks, batch 256) a run takes about 10 minutes on one core.
# Environment: RUNS, the configurations to run (default "ccge-explicit ccge-implicit sac");
# TRAIN_FLAGS, more `ccge train` flags for every run, e.g. "--lambda 0.1 --batch 128"; PARALLEL,
# the runs at a time (default 2, one per core); FIRST_SEED, the first seed (default 1: seeds
# FIRST_SEED to FIRST_SEED + SEEDS - 1, so a sweep can be extended with more seeds).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/waypoints}
steps=${2:-500000}
seeds=${3:-5}
runs=${RUNS:-ccge-explicit ccge-implicit sac}
train_flags=${TRAIN_FLAGS:-}
first_seed=${FIRST_SEED:-1}
last_seed=$((first_seed + seeds - 1))
# The -march=native build: the AVX-512 kernels make the runs ~2x faster than the portable one.
ccge=${CCGE:-./build/release-native/platform/host/ccge}
if [ ! -x "$ccge" ]; then
  cmake --preset release-native >/dev/null
  cmake --build --preset release-native --target ccge
fi
mkdir -p "$out"
jobs=()
for seed in $(seq "$first_seed" "$last_seed"); do
  for run in $runs; do
    case "$run" in
      ccge-explicit) flags="--algo ccge --uncertainty explicit" ;;
      ccge-implicit) flags="--algo ccge --uncertainty implicit" ;;
      sac) flags="--algo sac" ;;
      *) echo "unknown run '$run' (ccge-explicit, ccge-implicit or sac)" >&2; exit 2 ;;
    esac
    jobs+=("$flags $train_flags --seed $seed --out $out/$run-$seed")
  done
done
parallel=${PARALLEL:-2}
threads=0  # one run at a time: each update on two threads where the machine has them
[ "$parallel" -gt 1 ] && threads=1
printf '%s\n' "${jobs[@]}" | xargs -P "$parallel" -I{} sh -c \
  "$ccge train --task waypoints --steps $steps --eval-every 10000 --eval-episodes 10 \
     --checkpoint-every 0 --no-replay-in-checkpoint --update-threads $threads {} \
     > /dev/null 2>&1 || echo 'failed: {}'"
# Each final policy on 100 evaluation episodes (the first 10 are the ones above), beside the
# oracle on the same episodes: final_eval.json, which summarize_results.py reads (and
# best_eval.json).
for seed in $(seq "$first_seed" "$last_seed"); do
  for run in $runs; do
    dir="$out/$run-$seed"
    [ -f "$dir/policy.bin" ] || continue
    "$ccge" eval --task waypoints --policy "$dir" --episodes 100 --json "$dir/final_eval.json" \
      > /dev/null || echo "failed: ccge eval of $dir"
    # The best evaluation's policy on 100 episodes it was not chosen on (10 to 109).
    [ -f "$dir/best_policy.bin" ] || continue
    "$ccge" eval --task waypoints --policy "$dir/best_policy.bin" --episodes 100 \
      --first-episode 10 --json "$dir/best_eval.json" > /dev/null ||
      echo "failed: ccge eval of $dir/best_policy.bin"
  done
done
/usr/bin/python3 scripts/plot_learning.py "$out/waypoints.png" "$out"/*/
echo "runs in $out; plot: $out/waypoints.png"
