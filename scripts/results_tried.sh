#!/usr/bin/env bash
# The table "What was tried" of docs/results.md, recomputed from the sweeps' run files: each
# --compare pairs a sweep with the one it changes, seed by seed, on the mean targets reached
# over the last 100k steps.
#   scripts/results_tried.sh [DIR]     DIR: the sweeps' parent (default docs/results)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cd "${1:-$here/../docs/results}"
R=waypoints-128-b256; L=$R-lambda0.03; S=waypoints-128-5seeds
/usr/bin/python3 "$here/summarize_results.py" waypoints/*/ $S/*/ $R/*/ waypoints-128-b512/*/ \
  $R-lambda0.0{1,2,3}/*/ $L-{implicit,buffer500k,targets1,targets5,utd2}/*/ \
  --compare $S/ccge-explicit:waypoints/ccge-explicit --compare $S/ccge-implicit:waypoints/ccge-implicit \
  --compare $R/ccge-explicit:$S/ccge-explicit --compare $R/ccge-implicit:$S/ccge-implicit \
  --compare waypoints-128-b512/ccge-implicit:$R/ccge-implicit \
  --compare $L/ccge-explicit:$R/ccge-explicit --compare $R-lambda0.02/ccge-explicit:$R/ccge-explicit \
  --compare $R-lambda0.01/ccge-explicit:$R/ccge-explicit \
  --compare $R/ccge-implicit:$R/ccge-explicit --compare $L-implicit/ccge-implicit:$L/ccge-explicit \
  --compare $L-targets1/ccge-implicit:$L-targets1/ccge-explicit \
  --compare $L-buffer500k/ccge-explicit:$L/ccge-explicit --compare $L-utd2/ccge-explicit:$L/ccge-explicit \
  --compare $L-targets1/ccge-explicit:$L-buffer500k/ccge-explicit \
  --compare $L-targets5/ccge-explicit:$L-buffer500k/ccge-explicit --compare $L-targets1/sac:$R/sac
