#!/usr/bin/python3
"""Control-latency benchmark history: compare the newest run with the previous ones,
and draw latency histograms and the history to PNG.

  scripts/bench_history.py compare HISTORY [--threshold 0.10] [--window 5] [--strict]
  scripts/bench_history.py plot HISTORY OUTDIR

HISTORY is the JSON-lines file that `bench_control_latency --history FILE` appends to (one
document per run of the benchmark; benchmarks/history/control_latency.jsonl in the repository).

compare: for every run of the newest document (a mode, learner state and rate), takes the
same run in up to --window earlier documents with the same step count, and flags each figure
that is worse than their median by more than --threshold (10%): the latency percentiles and
parameter ages (lower is better), steps, updates and combined throughput per second (higher is
better), and deadline misses (any increase over the median is flagged). Exit status 1 with
--strict when something regressed; 0 otherwise (the machines are shared: a flag asks for a
re-run before it is believed).

plot: OUTDIR/latency_histograms.png (the newest document's histograms, one panel per rate)
and OUTDIR/latency_history.png (p50 and p99.9 of each run, and the throughput, over the
documents in the file).
"""
import argparse
import json
import statistics
import sys

LOWER = ["latency_ns.p50", "latency_ns.p90", "latency_ns.p99", "latency_ns.p99.9",
         "latency_ns.max", "latency_ns_without_resets.p99.9", "parameter_age_updates.mean",
         "parameter_age_us.mean"]
HIGHER = ["control_steps_per_s", "learner_updates_per_s", "combined_per_s"]
COUNTS = ["deadline_misses", "queue_drops"]


def load(path):
    docs = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                docs.append(json.loads(line))
            except json.JSONDecodeError as e:
                sys.exit(f"{path}:{n}: not a JSON document: {e}")
    if not docs:
        sys.exit(f"{path}: no documents")
    return docs


def key(run):
    return (run["mode"], run["learner"], float(run["rate_hz"]))


def get(run, dotted):
    # "latency_ns.p99.9" -> run["latency_ns"]["p99.9"]; "combined_per_s" -> run["combined_per_s"]
    head, _, tail = dotted.partition(".")
    v = run.get(head)
    if tail:
        v = v.get(tail) if isinstance(v, dict) else None
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def label(k):
    mode, learner, rate = k
    return f"{mode}, learner {learner}, " + ("free-running" if rate == 0 else f"{rate:g} Hz")


def compare(args):
    docs = load(args.history)
    newest = docs[-1]
    earlier = [d for d in docs[:-1] if d.get("steps") == newest.get("steps")][-args.window:]
    print(f"newest: commit {newest.get('commit')}, {newest.get('steps')} steps, "
          f"{newest.get('cpu')}; compared with {len(earlier)} earlier run(s) of the same length")
    if not earlier:
        print("nothing to compare with yet")
        return 0
    regressions = 0
    for run in newest["runs"]:
        k = key(run)
        previous = [r for d in earlier for r in d["runs"] if key(r) == k]
        if not previous:
            print(f"  {label(k)}: new (no earlier run)")
            continue
        lines = []
        for metric, direction in [(m, "lower") for m in LOWER] + [(m, "higher") for m in HIGHER] + \
                [(m, "count") for m in COUNTS]:
            now = get(run, metric)
            past = [v for v in (get(r, metric) for r in previous) if v is not None]
            if now is None or not past:
                continue
            ref = statistics.median(past)
            if direction == "count":
                bad = now > ref
                change = f"{ref:g} -> {now:g}"
            elif ref <= 0:
                continue
            else:
                rel = now / ref - 1.0
                bad = rel > args.threshold if direction == "lower" else -rel > args.threshold
                change = f"{ref:.4g} -> {now:.4g} ({rel:+.1%})"
            if bad:
                lines.append(f"    REGRESSED {metric}: {change}")
        status = "regressed" if lines else "ok"
        print(f"  {label(k)}: {status}")
        for line in lines:
            print(line)
        regressions += len(lines)
    print(f"{regressions} figure(s) regressed by more than {args.threshold:.0%}")
    return 1 if regressions and args.strict else 0


def plot(args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import os

    docs = load(args.history)
    os.makedirs(args.outdir, exist_ok=True)
    newest = docs[-1]
    rates = sorted({float(r["rate_hz"]) for r in newest["runs"]})
    fig, axes = plt.subplots(len(rates), 1, figsize=(9, 3.2 * len(rates)), squeeze=False)
    for ax, rate in zip(axes[:, 0], rates):
        for run in newest["runs"]:
            if float(run["rate_hz"]) != rate or "histogram" not in run:
                continue
            h = run["histogram"]
            counts = h["counts"]
            edges = [h["first_edge_ns"] * 10 ** (i / h["bins_per_decade"])
                     for i in range(len(counts) + 1)]
            centres = [(a * b) ** 0.5 / 1000.0 for a, b in zip(edges[:-1], edges[1:])]
            total = max(1, sum(counts))
            ax.step(centres, [c / total for c in counts], where="mid",
                    label=f"{run['mode']}, learner {run['learner']} "
                          f"(p99.9 {run['latency_ns']['p99.9'] / 1000:.1f} us)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("control-step latency (us)")
        ax.set_ylabel("fraction of steps")
        ax.set_title(("free-running" if rate == 0 else f"paced at {rate:g} Hz") +
                     f", {newest.get('steps')} steps, commit {newest.get('commit')}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    hist_path = os.path.join(args.outdir, "latency_histograms.png")
    fig.savefig(hist_path, dpi=110)

    keys = sorted({key(r) for d in docs for r in d["runs"]})
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    xs = list(range(len(docs)))
    for k in keys:
        p50, p999, thr = [], [], []
        for d in docs:
            r = next((r for r in d["runs"] if key(r) == k), None)
            p50.append(r["latency_ns"]["p50"] / 1000.0 if r else float("nan"))
            p999.append(r["latency_ns"]["p99.9"] / 1000.0 if r else float("nan"))
            thr.append(r.get("combined_per_s", float("nan")) if r else float("nan"))
        line, = a1.plot(xs, p999, marker="o", label=label(k) + " p99.9")
        a1.plot(xs, p50, marker=".", linestyle="--", color=line.get_color())
        a2.plot(xs, thr, marker="o", color=line.get_color(), label=label(k))
    a1.set_yscale("log")
    a1.set_ylabel("latency (us): p99.9 solid, p50 dashed")
    a1.legend(fontsize=7)
    a1.grid(True, which="both", alpha=0.3)
    a2.set_yscale("log")
    a2.set_ylabel("steps + updates per second")
    a2.set_xlabel("benchmark run (history order)")
    a2.set_xticks(xs)
    a2.set_xticklabels([f"{d.get('commit', '?')}\n{d.get('steps')}" for d in docs], fontsize=7)
    a2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    hist2_path = os.path.join(args.outdir, "latency_history.png")
    fig.savefig(hist2_path, dpi=110)
    print(f"wrote {hist_path} and {hist2_path}")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare")
    c.add_argument("history")
    c.add_argument("--threshold", type=float, default=0.10)
    c.add_argument("--window", type=int, default=5)
    c.add_argument("--strict", action="store_true")
    q = sub.add_parser("plot")
    q.add_argument("history")
    q.add_argument("outdir")
    args = p.parse_args()
    return compare(args) if args.command == "compare" else plot(args)


if __name__ == "__main__":
    sys.exit(main())
