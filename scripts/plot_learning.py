#!/usr/bin/python3
"""Learning curves of `ccge train` runs: per configuration, the mean over seeds and the min-max
band, beside the PID oracle's level on the same evaluation episodes.

Usage: scripts/plot_learning.py OUT.png RUN_DIR [RUN_DIR...] [--oracle-level X
                                [--oracle-label TEXT]] [--title T]

Each RUN_DIR holds eval.csv and summary.json as `ccge train --out RUN_DIR` writes them.

Curves: runs are grouped by configuration: the algorithm (SAC, or CCGE with its uncertainty
estimate and, when it is not both, its use of the oracle), then, when a group mixes several
values of it, the lambda, updates per step, batch, hidden width, replay capacity or observation
size (summary.json's; for runs whose summary.json lacks it, the input width in the header of the
run's policy.bin). Seeds are what varies inside a curve. SAC runs in the same directories are
drawn beside CCGE's.

Top panel: targets reached (of the 5 of QuadX-Waypoints) or the evaluation return (other tasks),
the mean over each evaluation's deterministic episodes, against environment steps. Bottom panel:
the guidance ratio, the share of training steps since the previous evaluation that executed the
oracle's action (0 for SAC).

The oracle's line: summary.json's "oracle" (the PID oracle flown on the run's evaluation
episodes, which `ccge train` writes) of the runs that have it; where their levels differ, the
legend says so and the line is their mean. --oracle-level X draws X instead (for runs whose
summary.json has no "oracle"), named by --oracle-label (default: "PID oracle (level given)").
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
from matplotlib.ticker import FuncFormatter  # noqa: E402

TASK_TITLES = {"waypoints": "QuadX-Waypoints", "hover": "QuadX-Hover", "pendulum": "Pendulum"}
WAYPOINTS_TARGETS = 5  # targets per QuadX-Waypoints episode (docs/sim.md)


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
    oracle = summary.get("oracle")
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
        "eval_episodes": config.get("eval_episodes"),
        "oracle": oracle if isinstance(oracle, dict) else None,
        "steps": [int(r["step"]) for r in rows],
        "targets": [float(r["mean_targets"]) for r in rows],
        "return": [float(r["mean_return"]) for r in rows],
        "guidance": [float(r["guidance_ratio"]) for r in rows],
    }


def base_label(run):
    """The group's short name: "sac", "ccge-explicit", "ccge-implicit-guidance", ..."""
    if run["algo"] != "ccge":
        return run["algo"]
    label = "ccge-" + run["uncertainty"] if run["uncertainty"] else "ccge"
    if run["oracle_use"] not in ("both", "", None):
        label += "-" + run["oracle_use"]
    return label


def base_legend(run):
    """The group's name for a reader: "SAC", "CCGE (explicit uncertainty)", ..."""
    if run["algo"] != "ccge":
        return run["algo"].upper()
    label = "CCGE"
    if run["oracle_use"] not in ("both", "", None):
        label += f", {run['oracle_use']} only"
    if run["uncertainty"]:
        label += f" ({run['uncertainty']} uncertainty)"
    return label


def replay_text(capacity):
    return f"{capacity // 1000}k" if capacity % 1000 == 0 else str(capacity)


# Settings that split a group's runs into separate curves when they differ within it: the key,
# how the curve's short name shows it, and how its legend entry does.
SPLIT_KEYS = (("lambda", "lambda={:g}", lambda v: f"lambda {v:g}"),
              ("updates_per_step", "updates/step={}", lambda v: f"{v} updates per step"),
              ("batch", "batch={}", lambda v: f"batch {v}"),
              ("hidden", "hidden={}", lambda v: f"hidden {v}"),
              ("replay_capacity", "replay={}", lambda v: f"replay {replay_text(v)}"),
              ("observation_size", "obs={}", lambda v: f"{v} observed values"))


def curves(runs):
    """The curves: [(short name, legend name without the seed count, runs)] in first-seen
    order. A setting in SPLIT_KEYS that differs within a group names its curves; a run without
    it (a summary.json without the field) gets "?" and a curve of its own."""
    groups = OrderedDict()
    for run in runs:
        groups.setdefault(base_label(run), []).append(run)
    out = OrderedDict()
    for label, members in groups.items():
        varying = [(key, fmt, text) for key, fmt, text in SPLIT_KEYS
                   if len({m[key] for m in members}) > 1]
        for m in members:
            short = " ".join([label] + [fmt.format(m[key]) if m[key] is not None
                                        else fmt.split("{")[0] + "?"
                                        for key, fmt, _ in varying])
            if short not in out:
                legend = ", ".join([base_legend(m)] + [text(m[key]) if m[key] is not None
                                                       else f"{key} unknown"
                                                       for key, _, text in varying])
                out[short] = (legend, [])
            out[short][1].append(m)
    return [(short, legend, members) for short, (legend, members) in out.items()]


def group_runs(runs):
    """{short name: runs} of curves()."""
    return OrderedDict((short, members) for short, _, members in curves(runs))


def curve_legend(legend, seeds):
    """"CCGE (explicit uncertainty), 10 seeds: mean and min-max", or "..., 1 seed"."""
    return f"{legend}, {seeds} seeds: mean and min-max" if seeds > 1 else f"{legend}, 1 seed"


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


def steps_text(x, _=None):
    """An axis tick: 500000 -> "500k", 1500000 -> "1.5M"."""
    if abs(x) >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def number(value):
    return f"{value:.2f}" if abs(value) < 100 else f"{value:.0f}"


def oracle_line(runs, key, level=None, label=None):
    """(level, legend text) of the oracle's line, or None when there is none to draw. From
    --oracle-level (level, label) when given; otherwise from the runs' summary.json "oracle"
    (metric key "targets" -> mean_targets, "return" -> mean_return)."""
    if level is not None:
        return level, f"{label or 'PID oracle (level given)'}: {number(level)}"
    field = "mean_targets" if key == "targets" else "mean_return"
    found = [(r["oracle"][field], r["oracle"].get("episodes")) for r in runs
             if r["oracle"] and isinstance(r["oracle"].get(field), (int, float))]
    if not found:
        return None
    levels = [v for v, _ in found]
    episodes = sorted({e for _, e in found if e is not None})
    where = (f"same {episodes[0]} episode{'s' if episodes[0] != 1 else ''}"
             if len(episodes) == 1 else
             "the runs' evaluation episodes" if not episodes else
             f"{'/'.join(map(str, episodes))} episodes: the runs differ")
    mean = sum(levels) / len(levels)
    if max(levels) - min(levels) <= 1e-9 * max(1.0, abs(mean)):
        text = f"PID oracle ({where}): {number(levels[0])}"
    else:
        text = (f"PID oracle ({where}), mean {number(mean)}: differs between runs, "
                f"{number(min(levels))}-{number(max(levels))}")
    if len(found) < len(runs):
        text += f" (from {len(found)} of {len(runs)} runs)"
    return mean, text


def draw(runs, oracle_level=None, oracle_label=None, title=None):
    """The figure of the runs: the top panel's metric and the oracle, the guidance below."""
    tasks = sorted({r["task"] for r in runs})
    if len(tasks) > 1:
        print(f"plot_learning: warning: runs of several tasks ({', '.join(tasks)})",
              file=sys.stderr)
    waypoints = tasks == ["waypoints"]
    key = "targets" if waypoints else "return"
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.5, 7.5), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (_, legend, members) in enumerate(curves(runs)):
        color = colors[i % len(colors)]
        name = curve_legend(legend, len(members))
        for ax, metric in ((top, key), (bottom, "guidance")):
            steps, mean, low, high = band(members, metric)
            ax.plot(steps, mean, color=color, label=name)
            if len(members) > 1:
                ax.fill_between(steps, low, high, color=color, alpha=0.2, linewidth=0)
    line = oracle_line(runs, key, oracle_level, oracle_label)
    if line is not None:
        top.axhline(line[0], color="black", linestyle="--", linewidth=1, label=line[1])
    episodes = sorted({r["eval_episodes"] for r in runs if r["eval_episodes"]})
    per = f"{episodes[0]} " if len(episodes) == 1 else ""
    top.set_ylabel(f"targets reached of {WAYPOINTS_TARGETS}" if waypoints else
                   "evaluation return")
    names = ", ".join(TASK_TITLES.get(t, t) for t in tasks)
    top.set_title(title or f"{names}: deterministic evaluation, mean over {per}fixed episodes")
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize="small")
    bottom.set_ylabel("guidance ratio\n(share of steps flown by the oracle)")
    bottom.set_xlabel("environment steps")
    bottom.xaxis.set_major_formatter(FuncFormatter(steps_text))
    bottom.set_ylim(-0.02, 1.02)
    bottom.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(prog="plot_learning.py", description=__doc__.splitlines()[0])
    parser.add_argument("out", help="output PNG")
    parser.add_argument("runs", nargs="+", help="run directories of `ccge train`")
    parser.add_argument("--oracle-level", type=float, default=None,
                        help="draw this level as the oracle's (default: summary.json's oracle)")
    parser.add_argument("--oracle-label", default=None,
                        help="the legend's name of --oracle-level's line")
    parser.add_argument("--title", default=None)
    args = parser.parse_args(argv)
    if args.oracle_label is not None and args.oracle_level is None:
        parser.error("--oracle-label names the line of --oracle-level")

    runs = []
    for run_dir in args.runs:
        try:
            runs.append(read_run(run_dir))
        except (OSError, KeyError, ValueError, json.JSONDecodeError) as e:
            sys.exit(f"plot_learning: cannot read {run_dir}: {e}")
    fig = draw(runs, args.oracle_level, args.oracle_label, args.title)
    try:
        fig.savefig(args.out, dpi=120)
    except OSError as e:
        sys.exit(f"plot_learning: cannot write {args.out}: {e}")
    print(f"plot_learning: wrote {args.out} ({len(runs)} runs)")


if __name__ == "__main__":
    main()
