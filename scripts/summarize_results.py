#!/usr/bin/python3
"""Markdown tables of evaluation results across seeds, from `ccge train` run directories.

  summarize_results.py RUN_DIR [RUN_DIR...] [--metric mean_targets] [--steps 100000,200000]
                       [--baseline sac | --baseline SWEEP/GROUP] [--guidance-window A,B]
                       [--compare GROUP_A:GROUP_B ...]
  summarize_results.py RUN_DIR [RUN_DIR...] --headline [--steps 250000,500000]
                       [--reference ccge-explicit] [--published published.json]
                       [--curves iqm.png] [--profile profile.png] [--oracle-level X]
                       [--reps 10000] [--bootstrap-seed 0]

Runs are grouped by their directory name without the trailing -<seed> (ccge-explicit-3 ->
ccge-explicit). Runs from several sweep directories are named <sweep>/<group>.

The default report: for each group and step the mean over seeds, the interquartile mean (IQM:
the mean after cutting int(n/4) seeds from each end, stats.iqm), min and max.
Then per group: the peak of the mean curve, its mean over the last 100k steps, and at how many
evaluation steps the mean is above the baseline group's of the same sweep (ties counted apart).
--baseline <sweep>/<group> compares the groups of every sweep with that one group (a new sweep
against another sweep's SAC).
Where a run directory holds final_eval.json (`ccge eval --json` of its final policy, as
scripts/results_waypoints.sh writes it), a last table gives per group the final policy's
figure over that file's episodes, per seed and in the mean, beside the oracle's on the same
episodes, the policy's lead over the oracle in the mean over seeds with its standard error
across seeds, and the seeds whose policy is above the oracle by more than two standard errors
of the episode-by-episode difference. best_eval.json (`ccge eval --json` of best_policy.bin,
the policy of the run's best evaluation, on episodes that did not choose it) gets the same
table.
--compare A:B (repeatable) adds a table of what a change did: group A's mean over the last 100k
steps minus group B's, per seed and then the mean over seeds with its standard error. Paired by
seed over the seeds both groups have (a seed fixes the evaluation episodes, the targets and,
for the same network sizes, the initial weights, so the pair differs by the change alone) when
they share two or more; otherwise the two groups' means, with Welch's standard error.
With --guidance-window A,B (default 10000,50000), a last part gives per group the share of
rollout steps that executed the oracle's action between steps A and B (from eval.csv's
cumulative decisions and oracle_decisions), per seed, and its Spearman rank correlation with
the seed's mean over its last 100k steps: whether the runs that were guided longer early ended
better.

--headline: the comparison table as the paper reports it (Agarwal et al. 2021, stats.py): one
row per group and task (summary.json's config.task) with, at each of --steps, the IQM over
seeds with its stratified bootstrap 95% interval, the seeds counted, and with --reference the
probability that a run of the reference group scores above a run of the row's group on the
same task, P(reference > row), with its bootstrap interval. --published FILE adds a column of
published figures: a JSON object, group -> a number or a text ("3.2 [2.9, 3.5]"); a group it
names that has no runs gets a row of its own. Where the runs' summary.json has
"oracle": {METRIC: value} (the oracle on the same evaluation episodes), a line gives the
oracle's level per task. --curves FILE draws the IQM curves with their 95% bands per group
over the evaluation steps, one panel per task, with the oracle's level dashed (--oracle-level,
or summary.json's); --profile FILE draws the performance profiles (fraction of runs above each
score) with their bands at the last of --steps.

Every run given is accounted for: a run without eval.csv (both reports), and in the headline
one without summary.json, one whose summary.json says "finished": false or "interrupted": true,
or one without an evaluation at a step asked for (at that step), is listed under "Not
included" with the reason.
"""
import argparse
import csv
import json
import os
import re
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402

import stats  # noqa: E402


def iqm(values):
    """The interquartile mean (stats.iqm) as a float."""
    return float(stats.iqm(values))


def parse_window(ap, text):
    """--guidance-window A,B as two step counts with A < B, or an argparse error naming it."""
    try:
        window = [int(s) for s in text.split(",")]
    except ValueError:
        window = []
    if len(window) != 2 or not 0 <= window[0] < window[1]:
        ap.error(f"--guidance-window wants two step counts A,B with 0 <= A < B, got '{text}'")
    return window


def parse_steps(ap, text):
    """--steps as a list of positive step counts, or an argparse error naming it."""
    try:
        steps = [int(s) for s in text.split(",")]
    except ValueError:
        steps = []
    if not steps or min(steps) <= 0:
        ap.error(f"--steps wants positive step counts S1,S2,..., got '{text}'")
    return steps


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--metric", default="mean_targets")
    ap.add_argument("--steps", default="100000,200000,300000,400000,500000")
    ap.add_argument("--guidance-window", default="10000,50000",
                    help="steps A,B: guidance share between them against the final level")
    ap.add_argument("--baseline", default="sac",
                    help="group the others are compared with at every evaluation: a name "
                    "(default sac) for each sweep's own, or SWEEP/GROUP for one group of one sweep")
    ap.add_argument("--compare", action="append", default=[], metavar="A:B",
                    help="group A's mean over the last 100k steps minus group B's, paired by "
                    "seed where they share seeds (repeatable)")
    ap.add_argument("--headline", action="store_true",
                    help="the IQM table with bootstrap intervals and probabilities of improvement")
    ap.add_argument("--reference", help="headline: the group whose P(reference > other) is given")
    ap.add_argument("--published", help="headline: JSON file, group -> published figure")
    ap.add_argument("--curves", help="headline: PNG of the IQM curves with 95%% bands")
    ap.add_argument("--profile", help="headline: PNG of the performance profiles")
    ap.add_argument("--oracle-level", type=float,
                    help="the oracle's level drawn in --curves (default: summary.json's oracle)")
    ap.add_argument("--reps", type=int, default=stats.DEFAULT_REPS,
                    help="bootstrap resamples (default %(default)s)")
    ap.add_argument("--bootstrap-seed", type=int, default=stats.DEFAULT_SEED,
                    help="seed of the bootstrap resampling (default %(default)s)")
    args = ap.parse_args(argv)
    args.step_list = parse_steps(ap, args.steps)
    if args.reps < 100:
        ap.error(f"--reps wants at least 100 resamples, got {args.reps}")
    if not args.headline:
        for flag in ("reference", "published", "curves", "profile"):
            if getattr(args, flag) is not None:
                ap.error(f"--{flag} belongs to the --headline report")
    elif args.compare:
        ap.error("--compare belongs to the default report, not to --headline")
    args.compare_pairs = []
    for text in args.compare:
        pair = text.split(":")
        if len(pair) != 2 or not all(pair):
            ap.error(f"--compare wants two groups A:B, got '{text}'")
        args.compare_pairs.append(tuple(pair))
    return ap, args


def group_names(paths):
    """Each run directory's group: its name without the trailing -<seed>, prefixed with its
    sweep directory's name when the runs come from several sweeps."""
    parents = {os.path.dirname(os.path.normpath(run)) for run in paths}
    names = {}
    for run in paths:
        name = os.path.basename(os.path.normpath(run))
        group = re.sub(r"-\d+$", "", name)
        if len(parents) > 1:  # runs of several sweeps: keep them apart
            group = os.path.basename(os.path.dirname(os.path.normpath(run))) + "/" + group
        names[run] = group
    return names


def read_eval(path, metric):
    """eval.csv's rows and {step: metric}; a ValueError names the metric when it is no column."""
    with open(path, newline="") as f:
        table = list(csv.DictReader(f))
    if table and metric not in table[0]:
        raise ValueError(f"--metric {metric}: no such column in {path} "
                         f"(columns: {', '.join(table[0])})")
    return table, {int(r["step"]): float(r[metric]) for r in table}


def main(argv=None):
    ap, args = parse_args(argv)
    try:
        if args.headline:
            print(headline_main(args), end="")
        else:
            default_report(ap, args)
    except ValueError as e:
        ap.error(str(e))


def default_report(ap, args):
    steps = args.step_list
    window = parse_window(ap, args.guidance_window)
    groups = defaultdict(dict)
    counts = defaultdict(dict)  # group -> run -> {step: (decisions, oracle_decisions)}
    policy_files = {"final_eval.json": "final policy", "best_eval.json": "best policy"}
    flown = {f: defaultdict(dict) for f in policy_files}  # file -> group -> run -> its JSON
    left_out = []
    for run, group in group_names(args.runs).items():
        name = os.path.basename(os.path.normpath(run))
        path = os.path.join(run, "eval.csv")
        if not os.path.exists(path):
            left_out.append((run, "no eval.csv"))
            continue
        table, rows = read_eval(path, args.metric)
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

    for a, b in args.compare_pairs:
        for g in (a, b):
            if g not in groups:
                ap.error(f"--compare {a}:{b}: no group {g} among the runs "
                         f"({', '.join(sorted(groups))})")
    if args.compare_pairs:
        compare_table(groups, args.compare_pairs)

    for file, label in policy_files.items():
        if flown[file]:
            policy_table(flown[file], label)

    lines = [guidance_line(g, counts[g], groups[g], window) for g in sorted(counts)]
    if any(lines):
        print()
        print("\n".join(line for line in lines if line))
    if left_out:
        print()
        print(not_included_text(left_out), end="")


def not_included_text(left_out):
    """The "Not included" section: one line per run (or run at a step) and why."""
    lines = ["Not included:"] + [f"- {where}: {why}" for where, why in left_out]
    return "\n".join(lines) + "\n"


def step_label(step):
    """500000 -> "500k"; a step that is no whole thousand stays as it is."""
    return f"{step // 1000}k" if step % 1000 == 0 else str(step)


def read_summary(run):
    """(summary.json as a dict, None) or (None, why the run cannot be used)."""
    path = os.path.join(run, "summary.json")
    if not os.path.exists(path):
        return None, "no summary.json (cannot tell whether the run finished)"
    try:
        with open(path) as f:
            return json.load(f), None
    except (OSError, ValueError) as e:
        return None, f"summary.json cannot be read: {e}"


def unfinished_reason(summary):
    """Why summary.json's run is not a finished run, or None when it is one."""
    done, total = summary.get("steps_done"), summary.get("config", {}).get("steps")
    at = f"at step {done} of {total}"
    if summary.get("finished") is not True:
        return f'not finished (summary.json "finished": false, {at})'
    if summary.get("interrupted") is True:
        return f"interrupted {at} (ccge train --resume continues it)"
    return None


def load_headline_runs(paths, metric):
    """The finished runs as dicts (path, group, task, rows {step: metric}, summary), and the
    others as (path, reason) pairs."""
    runs, left_out = [], []
    for path, group in group_names(paths).items():
        eval_path = os.path.join(path, "eval.csv")
        if not os.path.exists(eval_path):
            left_out.append((path, "no eval.csv"))
            continue
        summary, why = read_summary(path)
        why = why or unfinished_reason(summary)
        if why is None:
            rows = read_eval(eval_path, metric)[1]
            why = None if rows else "eval.csv has no evaluations"
        if why is not None:
            left_out.append((path, why))
            continue
        runs.append({"path": path, "group": group, "task": summary["config"].get("task", "?"),
                     "rows": rows, "summary": summary})
    return runs, left_out


def scores_at(runs, step, left_out=None):
    """{(group, task): [scores]} of the runs evaluated at step; with left_out, each run that
    was not is added to it with the reason."""
    cells = defaultdict(list)
    for run in runs:
        if step in run["rows"]:
            cells[(run["group"], run["task"])].append(run["rows"][step])
        elif left_out is not None:
            left_out.append((f"{run['path']} at {step_label(step)}",
                             f"no evaluation at step {step} (its last is {max(run['rows'])})"))
    return cells


def read_published(path):
    """--published FILE: a JSON object, group -> a number or a text."""
    try:
        with open(path) as f:
            table = json.load(f)
    except (OSError, ValueError) as e:
        raise ValueError(f"--published {path}: {e}")
    if not isinstance(table, dict) or not all(
            isinstance(v, (int, float, str)) and not isinstance(v, bool) for v in table.values()):
        raise ValueError(f"--published {path}: wants a JSON object of group -> number or text")
    return table


def interval_text(point, ci):
    """"3.10 [2.80, 3.40]", or "3.10 [no CI: 1 seed]" when there is no interval."""
    if ci is None:
        return f"{point:.2f} [no CI: 1 seed]"
    return f"{point:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def improvement_cell(cells, reference, key, reps, seed):
    """P(reference > the row's group) on the row's task at one step, or "-"."""
    group, task = key
    if group == reference or (reference, task) not in cells or key not in cells:
        return "-"
    point, ci = stats.probability_of_improvement(cells[(reference, task)], cells[key], reps, seed)
    return interval_text(point, ci)


def oracle_levels(runs, metric):
    """{task: [the oracle's metric from each run's summary.json "oracle"]}."""
    levels = defaultdict(list)
    for run in runs:
        oracle = run["summary"].get("oracle")
        if isinstance(oracle, dict) and isinstance(oracle.get(metric), (int, float)):
            levels[run["task"]].append(float(oracle[metric]))
    return levels


def oracle_line(runs, metric):
    """The oracle's level per task from the runs' summary.json, or "" when none has it."""
    parts = []
    for task, values in sorted(oracle_levels(runs, metric).items()):
        low, high = min(values), max(values)
        level = (f"{low:.2f}" if low == high else
                 f"{low:.2f}-{high:.2f} (mean {np.mean(values):.2f})")
        parts.append(f"{task} {level} ({len(values)} runs)")
    return f"Oracle on the same evaluation episodes ({metric}): " + "; ".join(parts) + "\n" \
        if parts else ""


def headline_table(runs, steps, reference, published, reps, seed, left_out):
    """The markdown table's lines; runs without an evaluation at a step join left_out."""
    at = {s: scores_at(runs, s, left_out) for s in steps}
    keys = sorted({(r["group"], r["task"]) for r in runs})
    head = ["method", "task", "seeds"] + [f"IQM at {step_label(s)} [95% CI]" for s in steps]
    if reference:
        head += [f"P({reference} > it) at {step_label(s)} [95% CI]" for s in steps]
    if published is not None:
        head.append("published")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in keys:
        counts = [len(at[s].get(key, [])) for s in steps]
        row = [key[0], key[1], str(counts[0]) if len(set(counts)) == 1 else
               " / ".join(map(str, counts))]
        row += [interval_text(*stats.iqm_ci(at[s][key], reps, seed)) if key in at[s] else "-"
                for s in steps]
        if reference:
            row += [improvement_cell(at[s], reference, key, reps, seed) for s in steps]
        if published is not None:
            row.append(published_text(published.get(key[0])))
        lines.append("| " + " | ".join(row) + " |")
    for group in sorted(set(published or {}) - {k[0] for k in keys}):
        row = [group, "-", "0"] + ["-"] * (len(head) - 4) + [published_text(published[group])]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def published_text(value):
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, (int, float)) else value


def headline_report(paths, steps, metric="mean_targets", reference=None, published=None,
                    curves=None, profile=None, oracle_level=None, reps=stats.DEFAULT_REPS,
                    seed=stats.DEFAULT_SEED):
    """The headline report of run directories as markdown text (and the figures asked for).
    published is a dict (group -> figure) or None. A ValueError names the bad argument."""
    if reference is not None and reference not in set(group_names(paths).values()):
        raise ValueError(f"--reference {reference}: no such group among the runs "
                         f"({', '.join(sorted(set(group_names(paths).values())))})")
    runs, left_out = load_headline_runs(paths, metric)
    lines = headline_table(runs, steps, reference, published, reps, seed, left_out)
    text = "\n".join(lines) + "\n\n"
    text += (f"{metric}; IQM: the mean over the middle half of the seeds (int(n/4) cut from each "
             f"end); 95% CI: stratified bootstrap percentile interval over {reps} resamples "
             f"(seed {seed})")
    text += (f"; P({reference} > it): the probability that a run of {reference} scores above "
             "a run of the row's method on the same task, ties counting one half.\n"
             if reference else ".\n")
    text += oracle_line(runs, metric)
    if curves:
        plot_curves(runs, curves, metric, oracle_level, min(reps, CURVE_REPS), seed)
        text += f"IQM curves: {curves}\n"
    if profile:
        plot_profiles(runs, steps[-1], profile, metric, reps, seed)
        text += f"Performance profiles at {step_label(steps[-1])}: {profile}\n"
    if left_out:
        text += "\n" + not_included_text(left_out)
    return text


def headline_main(args):
    published = read_published(args.published) if args.published else None
    return headline_report(args.runs, args.step_list, args.metric, args.reference, published,
                           args.curves, args.profile, args.oracle_level, args.reps,
                           args.bootstrap_seed)


# The bootstrap resamples per point of a curve (rliable's choice for curves): a curve has one
# interval per evaluation step and method.
CURVE_REPS = 2000


def pyplot():
    """matplotlib's pyplot on the Agg backend (files only, no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def task_axes(plt, tasks, ylabel):
    fig, axes = plt.subplots(1, len(tasks), figsize=(6 * len(tasks), 4.5), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        ax.set_title(task)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    return fig, dict(zip(tasks, axes[0]))


def plot_curves(runs, path, metric, oracle_level, reps, seed):
    """IQM over seeds at every evaluation step with its 95% band, per group, one panel per
    task; the oracle's level dashed."""
    plt = pyplot()
    tasks = sorted({r["task"] for r in runs}) or ["(no runs)"]
    fig, axes = task_axes(plt, tasks, f"IQM of {metric}")
    oracle = oracle_levels(runs, metric)
    for (group, task) in sorted({(r["group"], r["task"]) for r in runs}):
        mine = [r for r in runs if r["group"] == group and r["task"] == task]
        steps = sorted(set().union(*(r["rows"] for r in mine)))
        points, lows, highs = [], [], []
        for s in steps:
            point, ci = stats.iqm_ci([r["rows"][s] for r in mine if s in r["rows"]], reps, seed)
            points.append(point)
            lows.append(point if ci is None else ci[0])
            highs.append(point if ci is None else ci[1])
        line, = axes[task].plot(steps, points, label=f"{group} ({len(mine)} seeds)")
        axes[task].fill_between(steps, lows, highs, color=line.get_color(), alpha=0.2)
    for task, ax in axes.items():
        level = oracle_level if oracle_level is not None else (
            float(np.mean(oracle[task])) if oracle.get(task) else None)
        if level is not None:
            ax.axhline(level, color="k", linestyle="--", label=f"oracle ({level:.2f})")
        ax.set_xlabel("environment steps")
        ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_profiles(runs, step, path, metric, reps, seed):
    """Performance profiles at step: the fraction of runs scoring above tau, per group, with
    its 95% band, one panel per task."""
    plt = pyplot()
    cells = scores_at(runs, step)
    tasks = sorted({task for _, task in cells}) or ["(no runs)"]
    fig, axes = task_axes(plt, tasks, f"fraction of runs with {metric} > tau")
    for task in tasks:
        mine = {g: v for (g, t), v in sorted(cells.items()) if t == task}
        if not mine:
            continue
        taus = stats.tau_grid(np.concatenate(list(mine.values())))
        for group, values in mine.items():
            fractions, low, high = stats.performance_profile(values, taus, reps, seed)
            line, = axes[task].plot(taus, fractions, drawstyle="steps-post",
                                    label=f"{group} ({len(values)} seeds)")
            if low is not None:
                axes[task].fill_between(taus, low, high, step="post", color=line.get_color(),
                                        alpha=0.2)
        axes[task].set_xlabel(f"tau ({metric} at {step_label(step)})")
        axes[task].set_ylim(-0.02, 1.02)
        axes[task].legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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


def seed_of(name):
    """The trailing seed number of a run's name (ccge-explicit-3 -> 3), or None."""
    match = re.search(r"-(\d+)$", name)
    return int(match.group(1)) if match else None


def seed_text(seeds):
    """[1, 2, 3, 7] -> "1-3, 7"."""
    parts, start = [], None
    for i, s in enumerate(seeds):
        if start is None:
            start = s
        if i + 1 == len(seeds) or seeds[i + 1] != s + 1:
            parts.append(str(start) if start == s else f"{start}-{s}")
            start = None
    return ", ".join(parts)


def mean_sd(values):
    mean = sum(values) / len(values)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1) if len(values) > 1 else 0.0
    return mean, var ** 0.5


def compare_row(runs_a, runs_b):
    """(how, seeds, level A, level B, difference, its standard error) of two groups' means over
    their last 100k steps: paired over the seeds they share when there are two or more, else
    Welch (None for the error with fewer than two runs on a side)."""
    a = {seed_of(n): mean_of_last_100k(r) for n, r in runs_a.items()}
    b = {seed_of(n): mean_of_last_100k(r) for n, r in runs_b.items()}
    shared = sorted(s for s in set(a) & set(b) if s is not None)
    if len(shared) >= 2:
        diffs = [a[s] - b[s] for s in shared]
        mean, sd = mean_sd(diffs)
        return (f"paired, {len(shared)} seeds ({seed_text(shared)})",
                sum(a[s] for s in shared) / len(shared), sum(b[s] for s in shared) / len(shared),
                mean, sd / len(shared) ** 0.5)
    (ma, sa), (mb, sb) = mean_sd(list(a.values())), mean_sd(list(b.values()))
    se = ((sa ** 2 / len(a) + sb ** 2 / len(b)) ** 0.5
          if len(a) > 1 and len(b) > 1 else None)
    return f"unpaired (Welch), {len(a)} and {len(b)} seeds", ma, mb, ma - mb, se


def compare_table(groups, pairs):
    """--compare: per pair A:B, A's mean over the last 100k steps minus B's."""
    print()
    print("| A minus B | seeds | A, mean over the last 100k | B "
          "| A minus B, mean +- SE over seeds |")
    print("|---|---|---|---|---|")
    for a, b in pairs:
        how, level_a, level_b, diff, se = compare_row(groups[a], groups[b])
        error = ("-" if se is None else f"{se:.2f}" + (f" ({diff / se:.1f} SE)" if se > 0 else ""))
        print(f"| {a} minus {b} | {how} | {level_a:.2f} | {level_b:.2f} | {diff:+.2f} +- {error} |")


def episode_range(summary):
    """"100" for episodes 0-99, "10-109" for 100 episodes from episode 10."""
    first, n = summary.get("first_episode", 0), summary["episodes"]
    return str(n) if first == 0 else f"{first}-{first + n - 1}"

if __name__ == "__main__":
    main()
