#!/usr/bin/python3
"""Markdown table of evaluation results across seeds, from `ccge train` run directories.

  summarize_results.py RUN_DIR [RUN_DIR...] [--metric mean_targets] [--steps 100000,200000]
                       [--baseline sac | --baseline SWEEP/GROUP] [--guidance-window A,B]

Runs are grouped by their directory name without the trailing -<seed> (ccge-explicit-3 ->
ccge-explicit). For each group and step: the mean over seeds, the interquartile mean (the
paper's statistic; with 5 seeds the middle 3 after dropping the lowest and highest... computed
as the mean of the values between the 25th and 75th percentiles, inclusive), min and max.
Then per group: the peak of the mean curve, its mean over the last 100k steps, and at how many
evaluation steps the mean is above the baseline group's of the same sweep (ties counted apart).
Runs from several sweep directories are named <sweep>/<group>; --baseline <sweep>/<group>
compares the groups of every sweep with that one group (a new sweep against an earlier SAC).
Where a run directory holds final_eval.json (`ccge eval --json` of its final policy, as
scripts/results_waypoints.sh writes it), a last table gives per group the final policy's
figure over that file's episodes, per seed and in the mean, beside the oracle's on the same
episodes, the policy's lead over the oracle in the mean over seeds with its standard error
across seeds, and the seeds whose policy is above the oracle by more than two standard errors
of the episode-by-episode difference. best_eval.json (`ccge eval --json` of best_policy.bin,
the policy of the run's best evaluation, on episodes that did not choose it) gets the same
table.
With --guidance-window A,B (default 10000,50000), a last part gives per group the share of
rollout steps that executed the oracle's action between steps A and B (from eval.csv's
cumulative decisions and oracle_decisions), per seed, and its Spearman rank correlation with
the seed's mean over its last 100k steps: whether the runs that were guided longer early ended
better.
"""
import argparse
import csv
import json
import os
import re
from collections import defaultdict


def iqm(values):
    v = sorted(values)
    n = len(v)
    lo, hi = int(n * 0.25), n - int(n * 0.25)
    mid = v[lo:hi] if hi > lo else v
    return sum(mid) / len(mid)


def parse_window(ap, text):
    """--guidance-window A,B as two step counts with A < B, or an argparse error naming it."""
    try:
        window = [int(s) for s in text.split(",")]
    except ValueError:
        window = []
    if len(window) != 2 or not 0 <= window[0] < window[1]:
        ap.error(f"--guidance-window wants two step counts A,B with 0 <= A < B, got '{text}'")
    return window


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--metric", default="mean_targets")
    ap.add_argument("--steps", default="100000,200000,300000,400000,500000")
    ap.add_argument("--guidance-window", default="10000,50000",
                    help="steps A,B: guidance share between them against the final level")
    ap.add_argument("--baseline", default="sac",
                    help="group the others are compared with at every evaluation: a name "
                    "(default sac) for each sweep's own, or SWEEP/GROUP for one group of one sweep")
    args = ap.parse_args()
    steps = [int(s) for s in args.steps.split(",")]
    window = parse_window(ap, args.guidance_window)
    groups = defaultdict(dict)
    counts = defaultdict(dict)  # group -> run -> {step: (decisions, oracle_decisions)}
    policy_files = {"final_eval.json": "final policy", "best_eval.json": "best policy"}
    flown = {f: defaultdict(dict) for f in policy_files}  # file -> group -> run -> its JSON
    parents = {os.path.dirname(os.path.normpath(run)) for run in args.runs}
    for run in args.runs:
        name = os.path.basename(os.path.normpath(run))
        group = re.sub(r"-\d+$", "", name)
        if len(parents) > 1:  # runs of several sweeps: keep them apart
            group = os.path.basename(os.path.dirname(os.path.normpath(run))) + "/" + group
        path = os.path.join(run, "eval.csv")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            table = list(csv.DictReader(f))
        rows = {int(r["step"]): float(r[args.metric]) for r in table}
        groups[group][name] = rows
        if table and "oracle_decisions" in table[0]:
            counts[group][name] = {int(r["step"]): (int(r["decisions"]), int(r["oracle_decisions"]))
                                   for r in table}
        for file in policy_files:
            if os.path.exists(os.path.join(run, file)):
                with open(os.path.join(run, file)) as f:
                    flown[file][group][name] = json.load(f)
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

    # Per group: the mean over seeds at every evaluation step that all its seeds reached.
    def mean_curve(runs):
        common = set.intersection(*(set(r) for r in runs.values()))
        return {s: sum(r[s] for r in runs.values()) / len(runs) for s in sorted(common)}

    def sweep(group):  # the sweep directory in a group's name, if any
        return group.rsplit("/", 1)[0] if "/" in group else ""

    curves = {g: mean_curve(r) for g, r in groups.items()}
    named_baseline = "/" in args.baseline  # one group of one sweep, for the groups of every sweep
    if named_baseline and args.baseline not in curves:
        ap.error(f"--baseline {args.baseline}: no such group among the runs "
                 f"({', '.join(sorted(curves))})")
    print()
    for group, curve in sorted(curves.items()):
        if not curve:
            continue
        peak = max(curve, key=lambda s: (curve[s], -s))
        line = (f"{group}: peak mean {curve[peak]:.2f} at {peak // 1000}k, "
                f"mean over the last 100k steps {mean_of_last_100k(curve):.2f}")
        if named_baseline:
            base = curves[args.baseline]
        else:
            base = next((c for g, c in curves.items()
                         if g.split("/")[-1] == args.baseline and sweep(g) == sweep(group)), None)
        if base is not None and base is not curve:
            shared = [s for s in curve if s in base]
            above = sum(curve[s] > base[s] for s in shared)
            ties = sum(curve[s] == base[s] for s in shared)
            line += (f"; above {args.baseline} at {above} of {len(shared)} evaluations"
                     f" ({ties} equal)")
        print(line)

    for file, label in policy_files.items():
        if flown[file]:
            policy_table(flown[file], label)

    lines = [guidance_line(g, counts[g], groups[g], window) for g in sorted(counts)]
    if any(lines):
        print()
        print("\n".join(line for line in lines if line))


def by_seed(names):
    """Run names in the order of their trailing seed number (ccge-2 before ccge-10)."""
    def seed(name):
        match = re.search(r"\d+$", name)
        return int(match.group()) if match else 0
    return sorted(names, key=seed)


def mean_of_last_100k(rows):
    """The mean of a {step: value} curve over the evaluations of its last 100k steps."""
    last = max(rows)
    tail = [v for s, v in rows.items() if s > last - 100000]
    return sum(tail) / len(tail)


def guidance_share(run_counts, first, last):
    """The share of rollout decisions between steps first and last that took the oracle's
    action; None if either end was not logged (step 0 counts as no decisions yet)."""
    start = (0, 0) if first == 0 else run_counts.get(first)
    end = run_counts.get(last)
    if start is None or end is None or end[0] <= start[0]:
        return None
    return (end[1] - start[1]) / (end[0] - start[0])


def ranks(values):
    """Ranks from 1, ties given the mean of the ranks they span."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    out = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            out[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return out


def spearman(x, y):
    """Spearman's rank correlation (Pearson's on the ranks); None when either is constant."""
    rx, ry = ranks(x), ranks(y)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    sxx, syy = sum((a - mx) ** 2 for a in rx), sum((b - my) ** 2 for b in ry)
    return sxy / (sxx * syy) ** 0.5 if sxx > 0 and syy > 0 else None


def guidance_line(group, run_counts, run_metric, window):
    """One group's guidance share in the window against each seed's mean over its last 100k."""
    pairs = []
    for name in by_seed(run_counts):
        share = guidance_share(run_counts[name], *window)
        if share is not None:
            pairs.append((name, share, mean_of_last_100k(run_metric[name])))
    if len(pairs) < 3 or not any(p[1] for p in pairs):  # too few seeds, or never guided (SAC)
        return ""
    rho = spearman([p[1] for p in pairs], [p[2] for p in pairs])
    per_seed = ", ".join(f"{p[1]:.2f}/{p[2]:.2f}" for p in pairs)
    return (f"{group}: guidance over {window[0] // 1000}k-{window[1] // 1000}k against the mean "
            f"over the last 100k, Spearman {'-' if rho is None else f'{rho:+.2f}'} over "
            f"{len(pairs)} seeds (guidance/level per seed: {per_seed})")


def policy_table(by_group, label):
    """Per group: a saved policy flown by ccge eval, beside the oracle on the same episodes."""
    print()
    print(f"| run | {label}, episodes | mean over seeds | per seed | oracle, same episodes "
          "| minus the oracle, mean +- SE over seeds | seeds above the oracle |")
    print("|---|---|---|---|---|---|---|")
    for group, runs in sorted(by_group.items()):
        names = by_seed(runs)
        mine = [runs[n]["policy"]["mean_targets"] for n in names]
        episodes = sorted({episode_range(runs[n]) for n in names})
        oracle = sorted({round(runs[n]["oracle"]["mean_targets"], 2) for n in names
                         if runs[n].get("oracle")})
        above = sum(1 for n in names if runs[n].get("policy_minus_oracle") and
                    runs[n]["policy_minus_oracle"]["mean_targets"] >
                    2 * runs[n]["policy_minus_oracle"]["se_targets"])
        print(f"| {group} | {'/'.join(episodes)} | {sum(mine) / len(mine):.2f} "
              f"(IQM {iqm(mine):.2f}) | {', '.join(f'{v:.2f}' for v in mine)} | "
              f"{'/'.join(f'{o:.2f}' for o in oracle) or '-'} | {margin_over_seeds(runs, names)} "
              f"| {above} of {len(names)} |")


def margin_over_seeds(runs, names):
    """The policy's lead over the oracle (each seed's own paired difference), its mean over
    seeds with the standard error of that mean across seeds, and the mean in those errors:
    "+0.55 +- 0.45 (1.2 SE)". "-" with fewer than two seeds that have the difference."""
    diffs = [runs[n]["policy_minus_oracle"]["mean_targets"] for n in names
             if runs[n].get("policy_minus_oracle")]
    if len(diffs) < 2:
        return "-"
    mean = sum(diffs) / len(diffs)
    sd = (sum((d - mean) ** 2 for d in diffs) / (len(diffs) - 1)) ** 0.5
    se = sd / len(diffs) ** 0.5
    return f"{mean:+.2f} +- {se:.2f}" + (f" ({mean / se:.1f} SE)" if se > 0 else "")


def episode_range(summary):
    """"100" for episodes 0-99, "10-109" for 100 episodes from episode 10."""
    first, n = summary.get("first_episode", 0), summary["episodes"]
    return str(n) if first == 0 else f"{first}-{first + n - 1}"

if __name__ == "__main__":
    main()
