#!/usr/bin/python3
"""Learning curves of `ccge train` runs: the mean over seeds and a min-max band.

Usage: scripts/plot_learning.py OUT.png RUN_DIR [RUN_DIR...] [--oracle-level X] [--title T]

Each RUN_DIR holds eval.csv and summary.json as `ccge train --out RUN_DIR` writes them. Runs
are grouped by label ("sac", "ccge-explicit", "ccge-implicit", with the oracle use appended
when it is not "both", and the lambda, updates per step, batch, hidden width or replay capacity
when a group mixes several values of it, and the observation size: summary.json's, or for runs
that predate that field the input width in the header of the run's policy.bin); seeds are what
varies inside a group. Top panel:
targets reached (waypoints) or evaluation return (other tasks) against environment steps;
bottom panel: the guidance ratio (share of training decisions that executed the oracle's
action). --oracle-level draws the oracle's own level as a dashed line (e.g. the mean targets
reached of `ccge fly --task waypoints`).
"""
import argparse
import csv
import json
import os
import struct
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def policy_input_width(run_dir):
    """The first width in the header of the run's policy.bin or best_policy.bin (the network's
    input: the observation size), or None. Header: "CCGE-NET", then uint32 version, scalar
    size, layers, two activations, then the widths (core/include/ccge/nn/serialize.hpp)."""
    for name in ("policy.bin", "best_policy.bin"):
        try:
            with open(os.path.join(run_dir, name), "rb") as f:
                head = f.read(32)
        except OSError:
            continue
        if len(head) == 32 and head[:8] == b"CCGE-NET":
            return struct.unpack_from("<I", head, 28)[0]
    return None


def read_run(run_dir):
    path = os.path.join(run_dir, "eval.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path} has no evaluation rows yet")
    summary = {}
    summary_path = os.path.join(run_dir, "summary.json")
    if os.path.exists(summary_path):
        with open(summary_path) as f:
            summary = json.load(f)
    config = summary.get("config", {})
    return {
        "dir": run_dir,
        "task": config.get("task", "unknown"),
        "algo": config.get("algo", os.path.basename(os.path.normpath(run_dir))),
        "uncertainty": config.get("uncertainty", ""),
        "oracle_use": config.get("oracle_use", "both"),
        "lambda": config.get("lambda"),
        "updates_per_step": config.get("training", {}).get("updates_per_step"),
        "batch": config.get("batch"),
        "hidden": config.get("hidden"),
        "replay_capacity": config.get("replay_capacity"),
        "observation_size": (config["observation_size"] if "observation_size" in config
                             else policy_input_width(run_dir)),
        "seed": config.get("seed"),
        "steps": [int(r["step"]) for r in rows],
        "targets": [float(r["mean_targets"]) for r in rows],
        "return": [float(r["mean_return"]) for r in rows],
        "guidance": [float(r["guidance_ratio"]) for r in rows],
    }


def base_label(run):
    if run["algo"] != "ccge":
        return run["algo"]
    label = "ccge-" + run["uncertainty"] if run["uncertainty"] else "ccge"
    if run["oracle_use"] not in ("both", "", None):
        label += "-" + run["oracle_use"]
    return label


# Settings that split a label's runs into separate curves when they differ within it, and how
# the curve's name shows them.
SPLIT_KEYS = (("lambda", "lambda={:g}"), ("updates_per_step", "updates/step={}"),
              ("batch", "batch={}"), ("hidden", "hidden={}"),
              ("replay_capacity", "replay={}"), ("observation_size", "obs={}"))


def group_runs(runs):
    groups = OrderedDict()
    for run in runs:
        groups.setdefault(base_label(run), []).append(run)
    labelled = OrderedDict()
    for label, members in groups.items():
        varying = [(key, fmt) for key, fmt in SPLIT_KEYS
                   if len({m[key] for m in members}) > 1]
        for m in members:
            name = " ".join([label] + [fmt.format(m[key]) if m[key] is not None
                                       else fmt.split("{")[0] + "?" for key, fmt in varying])
            labelled.setdefault(name, []).append(m)
    return labelled


def band(members, key):
    """Mean, min and max over the runs that have each evaluation step."""
    by_step = {}
    for m in members:
        for step, value in zip(m["steps"], m[key]):
            by_step.setdefault(step, []).append(value)
    steps = sorted(by_step)
    mean = [sum(by_step[s]) / len(by_step[s]) for s in steps]
    low = [min(by_step[s]) for s in steps]
    high = [max(by_step[s]) for s in steps]
    return steps, mean, low, high


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", help="output PNG")
    parser.add_argument("runs", nargs="+", help="run directories of `ccge train`")
    parser.add_argument("--oracle-level", type=float, default=None,
                        help="draw the oracle's level as a horizontal dashed line")
    parser.add_argument("--title", default=None)
    args = parser.parse_args()

    runs = []
    for run_dir in args.runs:
        try:
            runs.append(read_run(run_dir))
        except (OSError, KeyError, ValueError, json.JSONDecodeError) as e:
            sys.exit(f"plot_learning: cannot read {run_dir}: {e}")
    tasks = sorted({r["task"] for r in runs})
    if len(tasks) > 1:
        print(f"plot_learning: warning: runs of several tasks ({', '.join(tasks)})",
              file=sys.stderr)
    waypoints = tasks == ["waypoints"]
    key = "targets" if waypoints else "return"
    metric = "targets reached" if waypoints else "evaluation return"

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, members) in enumerate(group_runs(runs).items()):
        color = colors[i % len(colors)]
        seeds = len(members)
        name = f"{label} ({seeds} seed{'s' if seeds != 1 else ''})"
        steps, mean, low, high = band(members, key)
        top.plot(steps, mean, color=color, label=name)
        if seeds > 1:
            top.fill_between(steps, low, high, color=color, alpha=0.2, linewidth=0)
        steps, mean, low, high = band(members, "guidance")
        bottom.plot(steps, mean, color=color, label=name)
        if seeds > 1:
            bottom.fill_between(steps, low, high, color=color, alpha=0.2, linewidth=0)
    if args.oracle_level is not None:
        top.axhline(args.oracle_level, color="black", linestyle="--", linewidth=1,
                    label="oracle")
    top.set_ylabel(metric)
    top.set_title(args.title or f"{', '.join(tasks)}: mean and min-max over seeds")
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize="small")
    bottom.set_ylabel("guidance ratio")
    bottom.set_xlabel("environment steps")
    bottom.set_ylim(-0.02, 1.02)
    bottom.grid(True, alpha=0.3)
    fig.tight_layout()
    try:
        fig.savefig(args.out, dpi=120)
    except OSError as e:
        sys.exit(f"plot_learning: cannot write {args.out}: {e}")
    print(f"plot_learning: wrote {args.out} ({len(runs)} runs)")


if __name__ == "__main__":
    main()
