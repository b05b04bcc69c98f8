#!/usr/bin/env bash
# Measures the SITL image (platform/cortex-m/sitl/fw_sitl.cpp) flying QuadX-Hover against the
# host's simulator under QEMU: emulated instructions per control step (the control path and the
# parameter pick-up apart) and per update, the worst control step of the run, what a Cortex-M7
# at --mhz would sustain at an assumed --ipc (instructions per cycle: QEMU counts
# instructions, not cycles), and where the wall time of the run goes (QEMU emulating the
# updates, the link, the host's simulation). No timed assertions: figures only.
#
# With --learning SEEDS, also the learning comparison: the on-target learner (locked mode)
# against the same onboard halves run on the host in process (ccge sitl --target host: the same
# sizes, replay, schedule and seeds), --learning-steps each, evaluated every --learning-eval-every
# steps on --learning-eval-episodes of `ccge train`'s evaluation episodes (QuadX-Hover's all start
# from the same state, so one episode is the mean of any number), and the table of both: the mean
# return over each half of the run, the evaluations flown without a crash, the last one. With
# --task waypoints the learning runs fly QuadX-Waypoints, and the table has the targets reached
# beside the PID oracle's on the same episodes.
#
# Usage: scripts/bench_sitl.sh [--steps N] [--ipc X] [--mhz F] [--cpu m7|m4|both]
#                              [--learning "1 2 3"] [--learning-steps N] [--only-learning]
#                              [--learning-eval-every K] [--learning-eval-episodes E]
#                              [--task hover|waypoints] [--out DIR]
# Build directories (configured and built here when missing): SITL_HOST_BUILD (default
# build/sitl-host, preset release), SITL_M7_BUILD (build/sitl-m7), SITL_M4_BUILD (build/sitl-m4).
set -euo pipefail
cd "$(dirname "$0")/.."

steps=2000
ipc=1.0
mhz=480
cpu=m7
learning=""
learning_steps=12000
learning_eval_every=1000
learning_eval_episodes=5
task=hover
counts=1
out=benchmarks/results/sitl-$(date -u +%Y%m%dT%H%M%SZ)
while [ $# -gt 0 ]; do
  case "$1" in
    --steps) steps=$2; shift 2 ;;
    --ipc) ipc=$2; shift 2 ;;
    --mhz) mhz=$2; shift 2 ;;
    --cpu) cpu=$2; shift 2 ;;
    --learning) learning=$2; shift 2 ;;
    --learning-steps) learning_steps=$2; shift 2 ;;
    --learning-eval-every) learning_eval_every=$2; shift 2 ;;
    --learning-eval-episodes) learning_eval_episodes=$2; shift 2 ;;
    --only-learning) counts=0; shift ;;
    --task) task=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "bench_sitl.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

host_build=${SITL_HOST_BUILD:-build/sitl-host}
m7_build=${SITL_M7_BUILD:-build/sitl-m7}
m4_build=${SITL_M4_BUILD:-build/sitl-m4}
mkdir -p "$out"

[ -f "$host_build/CMakeCache.txt" ] || cmake --preset release -B "$host_build" >/dev/null
cmake --build "$host_build" --target ccge
ccge_bin=$host_build/platform/host/ccge

cpus=()
case "$cpu" in
  m7) cpus=(m7) ;;
  m4) cpus=(m4) ;;
  both) cpus=(m7 m4) ;;
  *) echo "bench_sitl.sh: --cpu is m7, m4 or both" >&2; exit 2 ;;
esac

image_of() {  # builds and prints the image of $1 (m7 or m4)
  local dir preset
  if [ "$1" = m7 ]; then dir=$m7_build; preset=cortex-m7; else dir=$m4_build; preset=cortex-m4; fi
  [ -f "$dir/CMakeCache.txt" ] || cmake --preset "$preset" -B "$dir" >/dev/null
  cmake --build "$dir" --target fw_sitl >&2
  echo "$dir/platform/cortex-m/sitl/fw_sitl.elf"
}
machine_of() { if [ "$1" = m7 ]; then echo mps2-an500; else echo mps2-an386; fi; }

# --- instruction counts and wall time ----------------------------------------------------------
if [ "$counts" = 1 ]; then
for c in "${cpus[@]}"; do
  image=$(image_of "$c")
  run=$out/counts-$c
  echo "=== $c: $steps locked steps (learning from 500), evaluations every 1000 (3 episodes)"
  "$ccge_bin" sitl --overwrite --firmware "$image" --machine "$(machine_of "$c")" --steps "$steps" \
    --learning-starts 500 --eval-every 1000 --eval-episodes 3 --seed 1 --timeout 300 \
    --out "$run" | tail -4
  # Free mode, for the update rate the background reaches beside host-driven control steps.
  "$ccge_bin" sitl --overwrite --firmware "$image" --machine "$(machine_of "$c")" --mode free --steps 1000 \
    --learning-starts 200 --eval-every 0 --seed 1 --timeout 300 --out "$run-free" | tail -2
done

python3 - "$out" "$ipc" "$mhz" "${cpus[@]}" <<'EOF'
import csv, json, statistics, sys
out, ipc, mhz, cpus = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4:]
hz = mhz * 1e6 * ipc  # instructions per second on the part, at the assumed IPC

def stats_and_timing(run):
    """The target's Stats and the wall-time split from the run's summary.json."""
    summary = json.load(open(run + "/summary.json"))
    return summary["target_stats"], summary["timing"]

def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p / 100.0 * len(xs)))]

report = {"ipc": ipc, "mhz": mhz, "cpus": {}}
for c in cpus:
    run = f"{out}/counts-{c}"
    s, t = stats_and_timing(run)
    rows = list(csv.DictReader(open(run + "/steps.csv")))
    acted = lambda r: (int(r["flags"]) & 2) == 0
    train = [int(r["control_instructions"]) for r in rows if r["kind"] == "train" and acted(r)]
    evals = [int(r["control_instructions"]) for r in rows if r["kind"] == "eval"]
    picks = [int(r["pickup_instructions"]) for r in rows if int(r["pickup_instructions"]) > 1000]
    update = s["update_instructions_total"] / max(1, s["updates_measured"])
    control = statistics.median(train)
    pickup = statistics.median(picks) if picks else 0
    # Updates per second beside a 1 kHz loop: each update also costs one pick-up of its
    # publication on the control side.
    budget = hz - 1000 * control
    updates_per_s = budget / (update + pickup)
    mips = s["update_instructions_total"] / t["learner_wait_s"] / 1e6 if t["learner_wait_s"] else 0
    control_emulation = s["control_instructions_total"] / (mips * 1e6) if mips else 0
    free, _ = stats_and_timing(f"{run}-free")
    r = {
        "control_path_instructions": {"median": control, "p99": pct(train, 99), "max": max(train),
                                      "min": min(train)},
        "eval_step_instructions_median": statistics.median(evals) if evals else 0,
        "pickup_instructions_median": pickup, "pickups": len(picks),
        "worst_control_step_of_run": s["control_instructions_max"],
        "update_instructions_mean": update, "update_instructions_max": s["update_instructions_max"],
        "control_path_us": control / hz * 1e6, "worst_control_path_us": max(train) / hz * 1e6,
        "pickup_us": pickup / hz * 1e6, "update_ms": update / hz * 1e3,
        "updates_per_s_beside_1khz": updates_per_s,
        "stack_bytes_used": s["stack_bytes_used"], "heap_requests": s["heap_requests"],
        "wall_s": t["wall_s"], "sim_s": t["sim_s"], "action_wait_s": t["action_wait_s"],
        "learner_wait_s": t["learner_wait_s"], "other_wait_s": t["other_wait_s"],
        "steps_exchanged": t["steps"], "bytes": t["bytes_sent"] + t["bytes_received"],
        "qemu_mips_in_updates": mips, "control_emulation_s": control_emulation,
        "free_mode": {"steps": free["steps"], "updates": free["updates"],
                      "updates_per_step": free["updates"] / max(1, free["training_steps"])},
    }
    report["cpus"][c] = r
    print(f"\n{c}: control path median {control:.0f} instr (p99 {pct(train, 99)}, max {max(train)}), "
          f"evaluation step {r['eval_step_instructions_median']:.0f}, pick-up {pickup:.0f} "
          f"(x{len(picks)}), update {update:.0f} mean / {s['update_instructions_max']:.0f} max; "
          f"worst control step of the run {s['control_instructions_max']:.0f}")
    print(f"    at {mhz:.0f} MHz and IPC {ipc}: control path {r['control_path_us']:.1f} us "
          f"(worst {r['worst_control_path_us']:.1f}; target <= 50), pick-up {r['pickup_us']:.1f} us, "
          f"update {r['update_ms']:.2f} ms -> {updates_per_s:.0f} updates/s beside a 1 kHz loop "
          f"(target >= 100)")
    print(f"    wall {t['wall_s']:.1f} s for {t['steps']:.0f} exchanged steps: simulation "
          f"{t['sim_s']:.2f} s, Step->Action {t['action_wait_s']:.1f} s (of which QEMU emulating "
          f"control steps ~{control_emulation:.2f} s, the rest the link), Action->LearnerDone "
          f"{t['learner_wait_s']:.1f} s (QEMU emulating updates at ~{mips:.0f} MIPS), other "
          f"{t['other_wait_s']:.1f} s; {(t['bytes_sent'] + t['bytes_received']) / 1e3:.0f} kB "
          f"over the link; per step {1e3 * t['action_wait_s'] / t['steps']:.1f} ms link+control")
    print(f"    free mode: {free['updates']:.0f} updates in {free['training_steps']:.0f} training "
          f"steps ({r['free_mode']['updates_per_step']:.2f} per step at the link's pace)")
json.dump(report, open(f"{out}/sitl.json", "w"), indent=1)
print(f"\nwrote {out}/sitl.json")
EOF
fi

# --- learning: on the target against the host, same configuration -----------------------------
if [ -n "$learning" ]; then
  image=$(image_of m7)
  for seed in $learning; do
    for target in qemu host; do
      dir=$out/learn-$target-seed$seed
      echo "=== learning: $task, $target, seed $seed, $learning_steps steps"
      "$ccge_bin" sitl --task "$task" --overwrite --target "$target" --firmware "$image" \
        --steps "$learning_steps" \
        --eval-every "$learning_eval_every" --eval-episodes "$learning_eval_episodes" --seed "$seed" \
        --timeout 600 --out "$dir" | tail -3
    done
  done
  python3 - "$out" "$learning" "$task" <<'EOF'
import csv, json, statistics, sys
out, seeds, task = sys.argv[1], sys.argv[2].split(), sys.argv[3]
waypoints = task == "waypoints"
print("\nmean evaluation return over each half of the run (crash rate in parentheses"
      + ("; targets reached after it" if waypoints else "") + "), evaluations")
print("flown without a crash, the last evaluation")
print("| seed | target: first half | target: second half | host: first half | host: second half "
      "| without a crash (target / host) | last (target / host) |")
print("|---|---|---|---|---|---|---|")
summary = {"qemu": [], "host": []}
for seed in seeds:
    cells, clean, last = [], [], []
    for target in ("qemu", "host"):
        rows = list(csv.DictReader(open(f"{out}/learn-{target}-seed{seed}/eval.csv")))
        end = int(rows[-1]["step"])
        for half in (lambda s: s <= end // 2, lambda s: s > end // 2):
            part = [r for r in rows if half(int(r["step"]))]
            ret = statistics.mean(float(r["mean_return"]) for r in part)
            crash = statistics.mean(float(r["crash_rate"]) for r in part)
            targets = statistics.mean(float(r["mean_targets"]) for r in part)
            cells.append(f"{ret:.1f} ({100 * crash:.0f}%)"
                         + (f", {targets:.2f} targets" if waypoints else ""))
        summary[target].append(ret)  # the second half's
        clean.append(f"{sum(float(r['crash_rate']) == 0 for r in rows)} of {len(rows)}")
        last.append(f"{float(rows[-1]['mean_return']):.1f}")
    print(f"| {seed} | " + " | ".join(cells) + f" | {' / '.join(clean)} | {' / '.join(last)} |")
for t in ("qemu", "host"):
    v = summary[t]
    sd = statistics.stdev(v) if len(v) > 1 else 0.0
    print(f"{t}: mean of the seeds' second-half returns {statistics.mean(v):.1f} (sd {sd:.1f})")
oracle = json.load(open(f"{out}/learn-qemu-seed{seeds[0]}/summary.json"))["oracle"]
print(f"the PID oracle on the same evaluation episodes: return {oracle['mean_return']:.1f}, "
      f"targets {oracle['mean_targets']:.2f}, crash rate {oracle['crash_rate']:.2f}")
EOF
fi
