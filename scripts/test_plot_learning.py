#!/usr/bin/python3
"""Checks plot_learning.py on hand-made runs (ctest: plot_learning_groups): how it splits runs
into curves, the legend and axis labels a reader sees, and the oracle's line."""
import json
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
# A summary.json without the setting is its own curve, not merged or dropped.
check(names([run(updates=None), run(updates=2)]),
      {"ccge-explicit updates/step=?": [1], "ccge-explicit updates/step=2": [1]},
      "missing setting")
check(names([run(obs=23, seed=1), run(obs=26, seed=1), run(obs=23, seed=2)]),
      {"ccge-explicit obs=23": [1, 2], "ccge-explicit obs=26": [1]}, "observation size")

# The observation size of a run whose summary.json lacks the field: the input width in its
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


def write_run(root, name, targets, algo="ccge", uncertainty="explicit", oracle=None, seed=1,
              oracle_use="both", episodes=10):
    """A run directory as `ccge train` writes it: eval.csv, and summary.json with the oracle's
    level on the evaluation episodes when oracle is given (some runs have none)."""
    d = os.path.join(root, name)
    os.makedirs(d)
    with open(os.path.join(d, "eval.csv"), "w") as f:
        f.write("step,mean_targets,mean_return,guidance_ratio\n")
        for i, t in enumerate(targets):
            f.write(f"{(i + 1) * 10000},{t},{100 * t - 20},{0.3 if algo == 'ccge' else 0}\n")
    summary = {"config": {"task": "waypoints", "algo": algo, "uncertainty": uncertainty,
                          "oracle_use": oracle_use if algo == "ccge" else "off", "seed": seed,
                          "hidden": 128, "batch": 256, "lambda": 0.03, "eval_episodes": episodes,
                          "replay_capacity": 500000, "observation_size": 23,
                          "training": {"updates_per_step": 1}, "learner": {"gamma": 0.99}}}
    if oracle is not None:
        summary["oracle"] = {"episodes": episodes, "mean_targets": oracle,
                             "mean_return": 100 * oracle, "first_episode": 0}
    with open(os.path.join(d, "summary.json"), "w") as f:
        json.dump(summary, f)
    return d


def legend(fig, panel=0):
    return [t.get_text() for t in fig.axes[panel].get_legend().get_texts()]


def dashed(fig):
    """The y of each dashed horizontal line of the top panel."""
    return [line.get_ydata()[0] for line in fig.axes[0].get_lines()
            if line.get_linestyle() == "--"]


with tempfile.TemporaryDirectory() as d:
    new = [write_run(d, f"ccge-explicit-{s}", [0.5, 2 + s], oracle=3.3, seed=s) for s in (1, 2, 3)]
    new += [write_run(d, f"sac-{s}", [0, 0.1 * s], algo="sac", oracle=3.3, seed=s) for s in (1, 2)]
    fig = plot_learning.draw([plot_learning.read_run(r) for r in new])
    # CCGE and SAC of one directory side by side, each named for a reader, and the oracle of
    # the runs' summary.json on their evaluation episodes.
    check(legend(fig), ["CCGE (explicit uncertainty), 3 seeds: mean and min-max",
                        "SAC, 2 seeds: mean and min-max", "PID oracle (same 10 episodes): 3.30"],
          "legend of a sweep with SAC")
    check(dashed(fig), [3.3], "the oracle's line from summary.json")
    check(fig.axes[0].get_ylabel(), "targets reached of 5", "top axis")
    check(fig.axes[1].get_xlabel(), "environment steps", "x axis")
    check([plot_learning.steps_text(x) for x in (0, 50000, 500000, 1500000)],
          ["0", "50k", "500k", "1.5M"], "x ticks")
    check("oracle" in fig.axes[1].get_ylabel(), True, "guidance axis says what it counts")
    check(fig.axes[0].get_title(),
          "QuadX-Waypoints: deterministic evaluation, mean over 10 fixed episodes", "title")
    # The mean curve and the band: CCGE at 20k is the mean of 3, 4, 5.
    check(list(fig.axes[0].get_lines()[0].get_ydata()), [0.5, 4.0], "mean over seeds")
    # --oracle-level wins over summary.json, with its own name.
    fig = plot_learning.draw([plot_learning.read_run(r) for r in new], 3.0,
                             "PID oracle, 100 episodes")
    check(dashed(fig), [3.0], "--oracle-level")
    check(legend(fig)[-1], "PID oracle, 100 episodes: 3.00", "--oracle-label")
    # Levels that differ between runs: the mean, and the legend says so.
    other = write_run(d, "ccge-explicit-4", [1, 2], oracle=3.2, seed=4)
    fig = plot_learning.draw([plot_learning.read_run(r) for r in new + [other]])
    check(legend(fig)[-1],
          "PID oracle (same 10 episodes), mean 3.28: differs between runs, 3.20-3.30",
          "oracle levels that differ")
    # Runs without "oracle": no line unless --oracle-level gives it; one seed is "1 seed".
    old = [write_run(d, "old/ccge-implicit-1", [1, 2], uncertainty="implicit"),
           write_run(d, "old/ccge-explicit-guidance-1", [1, 2], oracle_use="guidance"),
           write_run(d, "old/sac-1", [0, 0], algo="sac")]
    fig = plot_learning.draw([plot_learning.read_run(r) for r in old])
    check(dashed(fig), [], "no oracle line without a level")
    check(legend(fig), ["CCGE (implicit uncertainty), 1 seed",
                        "CCGE, guidance only (explicit uncertainty), 1 seed", "SAC, 1 seed"],
          "legend of single runs")
    fig = plot_learning.draw([plot_learning.read_run(r) for r in old[:1] + new[:1]])
    check(legend(fig)[-1], "PID oracle (same 10 episodes): 3.30 (from 1 of 2 runs)",
          "oracle of some runs only")
    # A setting that splits a curve shows in its legend entry as a reader would write it.
    split = [write_run(d, "split/ccge-explicit-1", [1, 2], oracle=3.3),
             write_run(d, "split/ccge-explicit-2", [1, 2], oracle=3.3, seed=2)]
    with open(os.path.join(split[1], "summary.json")) as f:
        summary = json.load(f)
    summary["config"]["replay_capacity"] = 300000
    with open(os.path.join(split[1], "summary.json"), "w") as f:
        json.dump(summary, f)
    fig = plot_learning.draw([plot_learning.read_run(r) for r in split])
    check(legend(fig)[:2], ["CCGE (explicit uncertainty), replay 500k, 1 seed",
                            "CCGE (explicit uncertainty), replay 300k, 1 seed"], "split legend")
    # The command line: a PNG, and --oracle-label only with --oracle-level.
    out = os.path.join(d, "learning.png")
    plot_learning.main([out] + new)
    check(os.path.getsize(out) > 0, True, "the PNG is written")
    try:
        plot_learning.main([out, new[0], "--oracle-label", "x"])
        check("no error", "an error", "--oracle-label without --oracle-level")
    except SystemExit as e:
        check(e.code, 2, "--oracle-label without --oracle-level")
print("plot_learning groups: PASS")
