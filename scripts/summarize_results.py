#!/usr/bin/python3
"""Markdown table of evaluation results across seeds, from `ccge train` run directories.

  summarize_results.py RUN_DIR [RUN_DIR...] [--metric mean_targets] [--steps 100000,200000]

Runs are grouped by their directory name without the trailing -<seed> (ccge-explicit-3 ->
ccge-explicit). For each group and step: the mean over seeds, the interquartile mean (the
paper's statistic; with 5 seeds the middle 3 after dropping the lowest and highest... computed
as the mean of the values between the 25th and 75th percentiles, inclusive), min and max.
"""
import argparse
import csv
import os
import re
from collections import defaultdict


def iqm(values):
    v = sorted(values)
    n = len(v)
    lo, hi = int(n * 0.25), n - int(n * 0.25)
    mid = v[lo:hi] if hi > lo else v
    return sum(mid) / len(mid)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--metric", default="mean_targets")
    ap.add_argument("--steps", default="100000,200000,300000,400000,500000")
    args = ap.parse_args()
    steps = [int(s) for s in args.steps.split(",")]
    groups = defaultdict(dict)
    for run in args.runs:
        name = os.path.basename(os.path.normpath(run))
        group = re.sub(r"-\d+$", "", name)
        path = os.path.join(run, "eval.csv")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            rows = {int(r["step"]): float(r[args.metric]) for r in csv.DictReader(f)}
        groups[group][name] = rows
    print("| run | seeds | " + " | ".join(f"{s // 1000}k" for s in steps) + " |")
    print("|---|---|" + "---|" * len(steps))
    for group, runs in sorted(groups.items()):
        cells = []
        for s in steps:
            vals = [r[s] for r in runs.values() if s in r]
            if not vals:
                cells.append("-")
                continue
            cells.append(f"{sum(vals) / len(vals):.2f} (IQM {iqm(vals):.2f}, {min(vals):.1f}-{max(vals):.1f})")
        print(f"| {group} | {len(runs)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
