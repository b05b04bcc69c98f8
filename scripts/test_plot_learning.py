#!/usr/bin/python3
"""Checks how plot_learning.py splits runs into curves (ctest: plot_learning_groups)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_learning  # noqa: E402


def run(algo="ccge", uncertainty="explicit", lam=0.1, updates=1, batch=256, hidden=128,
        replay=300000, seed=1):
    return {"algo": algo, "uncertainty": uncertainty if algo == "ccge" else "",
            "oracle_use": "both", "lambda": lam, "updates_per_step": updates, "batch": batch,
            "hidden": hidden, "replay_capacity": replay, "seed": seed}


def names(runs):
    return {name: [m["seed"] for m in members]
            for name, members in plot_learning.group_runs(runs).items()}


def check(got, want, what):
    if got != want:
        sys.exit(f"FAIL {what}: got {got}, want {want}")


# Seeds of one configuration are one curve, named by algorithm and uncertainty only.
check(names([run(seed=1), run(seed=2), run(algo="sac", seed=1)]),
      {"ccge-explicit": [1, 2], "sac": [1]}, "seeds of one configuration")
# A setting that differs within a label splits it, and only that setting is named.
check(names([run(updates=2, seed=1), run(updates=1, seed=1), run(updates=2, seed=2)]),
      {"ccge-explicit updates/step=2": [1, 2], "ccge-explicit updates/step=1": [1]},
      "updates per step")
check(names([run(lam=0.03), run(lam=0.1), run(uncertainty="implicit")]),
      {"ccge-explicit lambda=0.03": [1], "ccge-explicit lambda=0.1": [1],
       "ccge-implicit": [1]}, "lambda within one label only")
check(names([run(lam=0.03, batch=512), run(lam=0.1, batch=256)]),
      {"ccge-explicit lambda=0.03 batch=512": [1], "ccge-explicit lambda=0.1 batch=256": [1]},
      "two settings")
check(names([run(replay=500000, seed=1), run(replay=300000, seed=1), run(replay=500000, seed=2)]),
      {"ccge-explicit replay=500000": [1, 2], "ccge-explicit replay=300000": [1]},
      "replay capacity")
# A summary.json without the setting (older runs) is its own curve, not merged or dropped.
check(names([run(updates=None), run(updates=2)]),
      {"ccge-explicit updates/step=?": [1], "ccge-explicit updates/step=2": [1]},
      "missing setting")
print("plot_learning groups: PASS")
