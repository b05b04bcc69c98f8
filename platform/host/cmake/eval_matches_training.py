"""ctest: `ccge eval` of a finished run's saved policy reproduces the evaluation it came from.

    python3 eval_matches_training.py <ccge> <run dir> <task> <episodes> [best] [--observation-size N]

By default the policy is policy.bin and the evaluation eval.csv's last row (the run evaluated
at its last step, the policy it exported); with `best` it is best_policy.bin and the row of the
step summary.json names for it. Return, targets, crash rate and length of the policy on the
same episodes must equal that row to the 9 significant digits eval.csv holds: same episodes,
same network, same arithmetic. With --observation-size, summary.json must record it: the size
the build was configured for (CCGE_WAYPOINTS_OBSERVED_TARGETS) is the one the run's networks
were compiled with.
"""

import argparse
import csv
import json
import os
import subprocess
import sys


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("ccge")
    p.add_argument("run")
    p.add_argument("task")
    p.add_argument("episodes", type=int)
    p.add_argument("which", nargs="?", default="last", choices=["last", "best"])
    p.add_argument("--observation-size", type=int)
    a = p.parse_args()
    summary = json.load(open(os.path.join(a.run, "summary.json")))
    if a.observation_size is not None:
        recorded = summary["config"]["observation_size"]
        if recorded != a.observation_size:
            fail(f"summary.json records observation_size {recorded}, the build was configured "
                 f"for {a.observation_size}")
        print(f"observation_size: {recorded}")
    rows = list(csv.DictReader(open(os.path.join(a.run, "eval.csv"))))
    if a.which == "best":
        step = summary["best_policy"]["step"]
        policy = os.path.join(a.run, "best_policy.bin")
        if step is None or not os.path.exists(policy):
            fail(f"the run names no best policy, or {policy} is missing")
        row = next((r for r in rows if int(r["step"]) == step), None)
        if row is None:
            fail(f"eval.csv has no row at the best policy's step {step}")
        print(f"best policy: step {step}")
    else:
        policy = os.path.join(a.run, "policy.bin")
        row = rows[-1]
    out = os.path.join(a.run, "eval-check.json")
    r = subprocess.run([a.ccge, "eval", "--task", a.task, "--policy", policy, "--episodes",
                        str(a.episodes), "--json", out], capture_output=True, text=True)
    print(r.stdout + r.stderr)
    if r.returncode != 0:
        fail(f"ccge eval failed ({r.returncode})")
    got = json.load(open(out))["policy"]
    for field in ("mean_return", "mean_targets", "crash_rate", "mean_length"):
        want = row[field]
        if f"{got[field]:.9g}" != f"{float(want):.9g}":
            fail(f"{field}: ccge eval gives {got[field]!r}, the run's evaluation {want}")
        print(f"{field}: {got[field]:.9g} (the same as eval.csv)")
    print("eval matches training: PASS")


if __name__ == "__main__":
    main()
