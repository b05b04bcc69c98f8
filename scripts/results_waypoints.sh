#!/usr/bin/env bash
# Reproduces docs/results.md: CCGE (explicit and implicit uncertainty) and SAC on
# QuadX-Waypoints with the PID oracle (sparse reward), SEEDS seeds each, STEPS environment steps,
# two runs at a time (one per core), then the learning-curve plot.
#   scripts/results_waypoints.sh [OUT_DIR] [STEPS] [SEEDS]
# Defaults: results/waypoints, 500000 steps, 5 seeds (about 15 x 2-4 minutes on 2 cores at the
# default 64x64 networks and batch 64).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/waypoints}
steps=${2:-500000}
seeds=${3:-5}
# The -march=native build: the AVX-512 kernels make the runs ~2x faster than the portable one.
ccge=${CCGE:-./build/release-native/platform/host/ccge}
if [ ! -x "$ccge" ]; then
  cmake --preset release-native >/dev/null
  cmake --build --preset release-native --target ccge
fi
mkdir -p "$out"
jobs=()
for seed in $(seq 1 "$seeds"); do
  jobs+=("--algo ccge --uncertainty explicit --seed $seed --out $out/ccge-explicit-$seed")
  jobs+=("--algo ccge --uncertainty implicit --seed $seed --out $out/ccge-implicit-$seed")
  jobs+=("--algo sac --seed $seed --out $out/sac-$seed")
done
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I{} sh -c \
  "$ccge train --task waypoints --steps $steps --eval-every 10000 --eval-episodes 10 \
     --checkpoint-every 0 --no-replay-in-checkpoint {} > /dev/null 2>&1 || echo 'failed: {}'"
/usr/bin/python3 scripts/plot_learning.py "$out/waypoints.png" "$out"/*/
echo "runs in $out; plot: $out/waypoints.png"
