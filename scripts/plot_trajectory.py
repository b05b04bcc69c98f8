#!/usr/bin/python3
"""Draws a flight in 3D with its targets: a `ccge fly` trajectory, or the guarded flight
`ccge eval --guard ... --trajectory DIR` writes, coloured by who flew each step.

Usage: scripts/plot_trajectory.py DIR [--episode N] [--out FILE.png]
DIR holds trajectory.csv and targets.csv as written by `ccge fly --out DIR` or `ccge eval
--trajectory DIR`. Where trajectory.csv has a `pilot` column (0: the learned policy flew the
step, 1: the PID oracle), the path is coloured by it; where DIR also holds
policy_trajectory.csv and oracle_trajectory.csv (the same episode flown by the policy alone and
by the oracle alone), they are drawn thin beside it.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir")
    parser.add_argument("--episode", type=int, default=0)
    parser.add_argument("--out", default=None, help="PNG path (default DIR/trajectory.png)")
    args = parser.parse_args()

    try:
        traj = [r for r in read_rows(os.path.join(args.dir, "trajectory.csv"))
                if int(r["episode"]) == args.episode]
        targets = [r for r in read_rows(os.path.join(args.dir, "targets.csv"))
                   if int(r["episode"]) == args.episode]
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"plot_trajectory: cannot read {args.dir}: {e}")
    if not traj:
        sys.exit(f"plot_trajectory: episode {args.episode} not in {args.dir}/trajectory.csv")

    xs = [float(r["x"]) for r in traj]
    ys = [float(r["y"]) for r in traj]
    zs = [float(r["z"]) for r in traj]
    reached = int(traj[-1]["targets_reached"])

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    guarded = "pilot" in traj[0]
    handles, labels = [], []
    if guarded:
        pilots = [int(r["pilot"]) for r in traj]
        for i in range(1, len(traj)):
            ax.plot(xs[i - 1:i + 1], ys[i - 1:i + 1], zs[i - 1:i + 1], linewidth=2.0,
                    color="tab:orange" if pilots[i] else "tab:blue")
        share = sum(pilots[1:]) / max(1, len(pilots) - 1)
        handles += [plt.Line2D([], [], color="tab:blue", linewidth=2),
                    plt.Line2D([], [], color="tab:orange", linewidth=2)]
        labels += ["guarded: the policy flies", f"guarded: the PID oracle flies ({share:.0%})"]
        for name, color, label in (("policy_trajectory.csv", "tab:cyan", "policy alone"),
                                   ("oracle_trajectory.csv", "tab:gray", "PID oracle alone")):
            path = os.path.join(args.dir, name)
            if not os.path.exists(path):
                continue
            other = [r for r in read_rows(path) if int(r["episode"]) == args.episode]
            ax.plot([float(r["x"]) for r in other], [float(r["y"]) for r in other],
                    [float(r["z"]) for r in other], color=color, linewidth=0.8, linestyle="--")
            handles.append(plt.Line2D([], [], color=color, linewidth=0.8, linestyle="--"))
            labels.append(f"{label}: {other[-1]['targets_reached']} targets")
    else:
        ax.plot(xs, ys, zs, color="tab:blue", linewidth=1.5, label="vehicle")
        handles.append(plt.Line2D([], [], color="tab:blue"))
        labels.append("vehicle")
    ax.scatter([xs[0]], [ys[0]], [zs[0]], color="black", marker="o", s=30, label="start")
    for i, t in enumerate(targets):
        color = "tab:green" if i < reached else "tab:red"
        ax.scatter([float(t["x"])], [float(t["y"])], [float(t["z"])], color=color, s=60,
                   marker="*", label="target reached" if i == 0 else None)
        ax.text(float(t["x"]), float(t["y"]), float(t["z"]) + 0.1, str(i), fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"episode {args.episode}: {reached} of {len(targets)} targets "
                 f"({len(traj) - 1} agent steps)")
    handles += [plt.Line2D([], [], color="black", marker="o", linestyle=""),
                plt.Line2D([], [], color="tab:green", marker="*", linestyle=""),
                plt.Line2D([], [], color="tab:red", marker="*", linestyle="")]
    labels += ["start", "target reached", "target not reached"]
    ax.legend(handles, labels, loc="upper left", fontsize=8)
    out = args.out or os.path.join(args.dir, "trajectory.png")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
