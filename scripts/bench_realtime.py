#!/usr/bin/python3
"""The real-time claim of the two-core runtime under load (docs/runtime.md, "Under a stressor").

Two parts, each at a paced rate (1 kHz by default) with the control thread on core 0
(SCHED_FIFO 80 where granted) and stress-ng (Debian's) pinned to core 1, the learner's core:

  misses      deadline misses attributable to ccge: the two-core loop with the learner busy,
              minus the pacer-only loop (an empty control step: the platform's own floor), both
              beside a CPU stressor on core 1. The two alternate in blocks (--block steps each)
              until each has run --steps, so both see the same minutes of the machine.
  diagnosis   where a busier control path comes from, --diag-steps each: the learner idle, busy,
              busy but publishing every 1,000 updates (almost no parameter pick-ups), and idle
              beside stress-ng alone: a CPU stressor (integer work, no memory traffic), a
              memory-bandwidth stressor and a cache stressor. A control path that is as slow
              beside stress-ng as beside the busy learner is slowed by the machine (the
              execution units and caches the vCPUs share), not by ccge.

Writes every bench_control_latency document and a summary to --out (a directory that must not
hold a summary yet) and prints the tables docs/runtime.md shows.

  scripts/bench_realtime.py [--steps 1000000] [--block 100000] [--diag-steps 100000]
                            [--rate 1000] [--out benchmarks/realtime] [--skip-misses]
Run it on a quiet machine: about 2 x steps / rate + 6 x diag-steps / rate seconds (45 minutes
with the defaults).
"""
import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.join(ROOT, "build", "release-native", "benchmarks", "bench_control_latency")


class Stressor:
    """stress-ng pinned to one CPU for the duration of a `with` block (None: no stressor)."""

    def __init__(self, kind, cpu=1):
        self.kind, self.cpu, self.proc = kind, cpu, None

    def __enter__(self):
        if self.kind is not None:
            self.proc = subprocess.Popen(
                ["stress-ng", f"--{self.kind}", "1", "--taskset", str(self.cpu), "--timeout", "0",
                 "--quiet"], stdout=subprocess.DEVNULL, start_new_session=True)
            time.sleep(1.0)  # running before the measurement starts
            if self.proc.poll() is not None:
                sys.exit(f"bench_realtime: stress-ng --{self.kind} exited at once")
        return self

    def __exit__(self, *exc):
        if self.proc is not None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        return False


def bench(args, steps, rate, extra, out_path):
    cmd = [BENCH, "--steps", str(steps), "--rate", str(rate), "--rt-priority", "80",
           "--out", out_path] + extra
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(out_path) as f:
        return json.load(f)


def run_of(doc, mode, learner):
    for r in doc["runs"]:
        if r["mode"] == mode and r["learner"] == learner:
            return r
    sys.exit(f"bench_realtime: no {mode}/{learner} run in the document")


def misses_part(args, out):
    """Alternating blocks of pacer-only and two-core busy, both beside stress-ng --cpu."""
    totals = {"pacer-only": {"steps": 0, "misses": 0, "worst_lateness_ns": 0, "steal_ms": 0.0,
                             "blocks": 0},
              "two-core busy": {"steps": 0, "misses": 0, "worst_lateness_ns": 0,
                                "steal_ms": 0.0, "blocks": 0, "learner_updates": 0}}
    block = 0
    while totals["two-core busy"]["steps"] < args.steps:
        n = min(args.block, args.steps - totals["two-core busy"]["steps"])
        for name, extra, mode, learner in (
                ("pacer-only", ["--mode", "pacer-only"], "pacer-only", "idle"),
                ("two-core busy", ["--mode", "two-core", "--learner", "busy"], "two-core",
                 "busy")):
            path = os.path.join(out, f"misses-{block:02d}-{mode}.json")
            with Stressor("cpu"):
                r = run_of(bench(args, n, args.rate, extra, path), mode, learner)
            t = totals[name]
            t["steps"] += r["steps"]
            t["misses"] += r["deadline_misses"]
            t["worst_lateness_ns"] = max(t["worst_lateness_ns"], r["worst_lateness_ns"])
            t["steal_ms"] += r["steal_ms"][0]
            t["blocks"] += 1
            if "learner_updates" in t:
                t["learner_updates"] += r["learner_updates"]
            print(f"  block {block}: {name:13s} {r['steps']} steps, {r['deadline_misses']} misses,"
                  f" steal {r['steal_ms'][0]:.0f} ms", flush=True)
        block += 1
    totals["attributable_misses"] = (totals["two-core busy"]["misses"] -
                                     totals["pacer-only"]["misses"])
    return totals


DIAGNOSIS = [  # name, bench flags, stressor on core 1, the run to read
    ("learner idle", ["--mode", "two-core", "--learner", "idle"], None, "idle"),
    ("learner busy", ["--mode", "two-core", "--learner", "busy"], None, "busy"),
    ("learner busy, publishing every 1000 updates",
     ["--mode", "two-core", "--learner", "busy", "--publish-every", "1000"], None, "busy"),
    ("learner idle + stress-ng --cpu", ["--mode", "two-core", "--learner", "idle"], "cpu", "idle"),
    ("learner idle + stress-ng --stream", ["--mode", "two-core", "--learner", "idle"], "stream",
     "idle"),
    ("learner idle + stress-ng --cache", ["--mode", "two-core", "--learner", "idle"], "cache",
     "idle"),
]


def diagnosis_part(args, out):
    rows = []
    for i, (name, extra, stressor, learner) in enumerate(DIAGNOSIS):
        path = os.path.join(out, f"diagnosis-{i}.json")
        with Stressor(stressor):
            r = run_of(bench(args, args.diag_steps, args.rate, extra, path), "two-core", learner)
        row = {"configuration": name, "control_path_ns": r["latency_ns_without_resets"],
               "pickup_ns": r["pickup_ns"], "deadline_misses": r["deadline_misses"],
               "parameter_pickups": r["parameter_pickups"],
               "learner_updates_per_s": r["learner_updates_per_s"], "steal_ms": r["steal_ms"][0]}
        rows.append(row)
        p = row["control_path_ns"]
        print(f"  {name:45s} p50 {p['p50']:7d}  p99 {p['p99']:7d}  p99.9 {p['p99.9']:8d} ns,"
              f" pick-ups {row['parameter_pickups']}, misses {row['deadline_misses']}",
              flush=True)
    return rows


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1000000)
    ap.add_argument("--block", type=int, default=100000)
    ap.add_argument("--diag-steps", type=int, default=100000)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "benchmarks", "realtime"))
    ap.add_argument("--skip-misses", action="store_true", help="the diagnosis only")
    args = ap.parse_args(argv)
    for name, value in (("--steps", args.steps), ("--block", args.block),
                        ("--diag-steps", args.diag_steps), ("--rate", args.rate)):
        if not value > 0:
            sys.exit(f"bench_realtime: {name} must be positive")
    if shutil.which("stress-ng") is None:
        sys.exit("bench_realtime: stress-ng is not installed (scripts/setup.sh installs it)")
    summary_path = os.path.join(args.out, "summary.json")
    if os.path.exists(summary_path):
        sys.exit(f"bench_realtime: {summary_path} exists: give another --out")
    os.makedirs(args.out, exist_ok=True)
    subprocess.run(["cmake", "--preset", "release-native"], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", "--preset", "release-native", "--target",
                    "bench_control_latency"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)

    summary = {"rate_hz": args.rate, "cpu_stressor_on_core": 1}
    print(f"bench_realtime: diagnosis, {args.diag_steps} steps each at {args.rate:g} Hz",
          flush=True)
    summary["diagnosis"] = diagnosis_part(args, args.out)
    if not args.skip_misses:
        print(f"bench_realtime: misses, {args.steps} steps each at {args.rate:g} Hz in blocks of"
              f" {args.block}, stress-ng --cpu on core 1", flush=True)
        summary["misses"] = misses_part(args, args.out)
        m = summary["misses"]
        print(f"bench_realtime: two-core busy {m['two-core busy']['misses']} misses of"
              f" {m['two-core busy']['steps']}, pacer-only {m['pacer-only']['misses']} of"
              f" {m['pacer-only']['steps']}: {m['attributable_misses']} attributable to ccge")
    tmp = summary_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    os.replace(tmp, summary_path)
    print(f"bench_realtime: {summary_path}")


if __name__ == "__main__":
    main(sys.argv[1:])
