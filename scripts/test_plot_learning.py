#!/usr/bin/python3
"""Checks how plot_learning.py splits runs into curves (ctest: plot_learning_groups)."""
import os
import struct
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_learning  # noqa: E402


def run(algo="ccge", uncertainty="explicit", lam=0.1, updates=1, batch=256, hidden=128,
        replay=300000, obs=26, seed=1):
    return {"algo": algo, "uncertainty": uncertainty if algo == "ccge" else "",
            "oracle_use": "both", "lambda": lam, "updates_per_step": updates, "batch": batch,
            "hidden": hidden, "replay_capacity": replay, "observation_size": obs, "seed": seed}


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
check(names([run(obs=23, seed=1), run(obs=26, seed=1), run(obs=23, seed=2)]),
      {"ccge-explicit obs=23": [1, 2], "ccge-explicit obs=26": [1]}, "observation size")

# The observation size of a run whose summary.json predates the field: the input width in its
# policy.bin header (a header as core/include/ccge/nn/serialize.hpp writes it, 35-128-128-8);
# summary.json's value wins when both exist; no policy file gives None.
with tempfile.TemporaryDirectory() as d:
    header = b"CCGE-NET" + struct.pack("<9I", 1, 4, 3, 1, 0, 35, 128, 128, 8)
    with open(os.path.join(d, "policy.bin"), "wb") as f:
        f.write(header + bytes(16))
    with open(os.path.join(d, "eval.csv"), "w") as f:
        f.write("step,mean_targets,mean_return,guidance_ratio\n10000,0.5,-10,0.3\n")
    with open(os.path.join(d, "summary.json"), "w") as f:
        f.write('{"config": {"algo": "ccge", "uncertainty": "explicit"}}')
    check(plot_learning.read_run(d)["observation_size"], 35, "width from policy.bin")
    with open(os.path.join(d, "summary.json"), "w") as f:
        f.write('{"config": {"algo": "ccge", "observation_size": 23}}')
    check(plot_learning.read_run(d)["observation_size"], 23, "summary.json first")
    os.remove(os.path.join(d, "policy.bin"))
    with open(os.path.join(d, "summary.json"), "w") as f:
        f.write('{"config": {"algo": "ccge"}}')
    check(plot_learning.read_run(d)["observation_size"], None, "no policy file")
print("plot_learning groups: PASS")
