#!/usr/bin/python3
"""The guard under conditions the policy never trained on: every run's guard.bin flown with
`ccge eval --guard` on the same evaluation episodes, policy alone, PID oracle alone and
guarded at each deploy lambda, in the unshifted task and under each shift; then the table over
runs, a plot per shift and the targets the deployment guide names.

    scripts/guard_sweep.py OUT RUN_DIR [RUN_DIR...] [--ccge PATH] [--episodes 100]
                           [--lambdas 0,0.01,...] [--hold 0] [--jobs 2] [--first-episode 0]

Each RUN_DIR holds guard.bin (`ccge train` writes it; `ccge export --checkpoint RUN_DIR` writes
it from a checkpoint). Per run and condition OUT/<run>/<condition>.json is `ccge eval --json`'s
output (reused when present: delete it to fly again). OUT/guard.md gets the tables, OUT/<condition>.png
the plots (targets reached and crash rate against lambda, the three controllers), and
OUT/trajectory/ one guarded flight in which the oracle takes over (scripts/plot_trajectory.py).

Statistics: for each condition and controller, the mean over runs of each run's mean over the
episodes, with the standard error over runs; paired differences (guarded - policy, guarded -
oracle) are taken per run, then over runs. The targets checked: unshifted, guarded targets
within 0.1 of the policy's; per shift, guarded crash rate at or below the lower of policy's
and oracle's, and guarded targets at or above the higher of the two minus 0.1, at the lambda
chosen on the unshifted task (the largest share of oracle steps whose unshifted targets stay
within 0.1 of the policy's).
"""
import argparse
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The conditions: a name, a description with units, and `ccge eval` flags.
CONDITIONS = [
    ("unshifted", "the task as trained", []),
    ("wind", "steady wind 4 m/s along +y with gusts of std 1 m/s (1 s correlation)",
     ["--wind-speed", "4", "--wind-direction", "1.5708", "--gust-std", "1", "--gust-time-constant", "1"]),
    ("strong-wind", "steady wind 8 m/s along +y with gusts of std 2 m/s (1 s correlation)",
     ["--wind-speed", "8", "--wind-direction", "1.5708", "--gust-std", "2", "--gust-time-constant", "1"]),
    ("heavy", "mass and inertia x1.3", ["--mass-scale", "1.3", "--inertia-scale", "1.3"]),
    ("heavier", "mass and inertia x1.6", ["--mass-scale", "1.6", "--inertia-scale", "1.6"]),
    ("weak-motor", "motor m0 at 70% thrust", ["--weak-motor", "0", "--weak-motor-thrust-scale", "0.7"]),
    ("weaker-motor", "motor m0 at 50% thrust", ["--weak-motor", "0", "--weak-motor-thrust-scale", "0.5"]),
    ("sensor-noise", "observation noise: rates 0.2 rad/s, angles 0.03 rad, velocity 0.1 m/s, "
     "position 0.05 m", ["--noise-angular-velocity", "0.2", "--noise-euler", "0.03",
                         "--noise-linear-velocity", "0.1", "--noise-position", "0.05"]),
    ("start-spread", "start spread +-0.5 m, +-0.3 rad, +-0.5 m/s, +-1 rad/s",
     ["--spread-position", "0.5", "--spread-euler", "0.3", "--spread-linear-velocity", "0.5",
      "--spread-angular-velocity", "1"]),
]


def mean_se(values):
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    m = sum(values) / n
    if n < 2:
        return m, 0.0
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return m, math.sqrt(var / n)


def fly(args, run, name, flags):
    out_dir = os.path.join(args.out, os.path.basename(os.path.normpath(run)))
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"{name}.json")
    if not os.path.exists(path):
        cmd = [args.ccge, "eval", "--task", "waypoints", "--guard", run, "--episodes",
               str(args.episodes), "--first-episode", str(args.first_episode), "--lambda",
               args.lambdas, "--hold", str(args.hold), "--json", path] + flags
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"guard_sweep: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return json.load(open(path))


def summarize(results):
    """results: run -> eval json. Per controller and lambda: mean +- se over runs."""
    runs = list(results.values())
    lambdas = [g["lambda"] for g in runs[0]["guarded"]]
    table = {"policy": {}, "oracle": {}, "guarded": []}
    for who in ("policy", "oracle"):
        for key in ("mean_targets", "crash_rate"):
            table[who][key] = mean_se([r[who][key] for r in runs])
    for i, lam in enumerate(lambdas):
        row = {"lambda": lam}
        for key in ("mean_targets", "crash_rate", "oracle_share"):
            row[key] = mean_se([r["guarded"][i][key] for r in runs])
        for other in ("policy", "oracle"):
            for key in ("mean_targets", "crash_rate"):
                row[f"{key}_minus_{other}"] = mean_se(
                    [r["guarded"][i][key] - r[other][key] for r in runs])
        table["guarded"].append(row)
    return table


def fmt(ms, digits=2):
    m, s = ms
    return f"{m:.{digits}f} +- {s:.{digits}f}"


def lam_text(lam):
    return "never" if lam >= 1e29 else f"{lam:g}"


def plot(name, description, table, path, n_runs):
    lams = [g["lambda"] for g in table["guarded"]]
    xs = list(range(len(lams)))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, key, label in ((axes[0], "mean_targets", "targets reached of 5"),
                           (axes[1], "crash_rate", "crash rate")):
        g = [r[key] for r in table["guarded"]]
        ax.errorbar(xs, [m for m, _ in g], yerr=[s for _, s in g], marker="o", color="tab:purple",
                    label="guarded (policy, oracle on the critics' call)")
        for who, color, text in (("policy", "tab:blue", "policy alone"),
                                 ("oracle", "tab:gray", "PID oracle alone")):
            m, s = table[who][key]
            ax.axhline(m, color=color, linestyle="--", label=f"{text}: {m:.2f}")
            ax.axhspan(m - s, m + s, color=color, alpha=0.12)
        ax.set_xticks(xs, [lam_text(v) for v in lams])
        ax.set_xlabel("deploy lambda (larger: the policy flies more)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{name}: {description} ({n_runs} runs, mean and SE over runs)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("runs", nargs="+")
    p.add_argument("--ccge", default="./build/release-native/platform/host/ccge")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--first-episode", type=int, default=0)
    p.add_argument("--lambdas", default="0,0.01,0.03,0.1,0.3,1,1e30")
    p.add_argument("--hold", type=int, default=0)
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    jobs = [(run, name, flags) for name, _, flags in CONDITIONS for run in a.runs]
    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        flown = list(pool.map(lambda j: fly(a, *j), jobs))
    results = {}
    for (run, name, _), j in zip(jobs, flown):
        results.setdefault(name, {})[run] = j
    tables = {name: summarize(results[name]) for name, _, _ in CONDITIONS}

    # The lambda chosen on the unshifted task: the largest oracle share whose targets stay
    # within 0.1 of the policy's.
    base = tables["unshifted"]
    ok = [i for i, g in enumerate(base["guarded"]) if g["mean_targets_minus_policy"][0] >= -0.1]
    chosen = max(ok, key=lambda i: base["guarded"][i]["oracle_share"][0]) if ok else None

    lines = [f"# The guard under shifts ({len(a.runs)} runs x {a.episodes} episodes, hold {a.hold})",
             "", "Mean over runs (+- standard error over runs); paired differences per run.", ""]
    met = 0
    for name, description, _ in CONDITIONS:
        t = tables[name]
        lines += [f"## {name}: {description}", "",
                  f"policy alone: targets {fmt(t['policy']['mean_targets'])}, crash rate "
                  f"{fmt(t['policy']['crash_rate'])}; PID oracle alone: targets "
                  f"{fmt(t['oracle']['mean_targets'])}, crash rate {fmt(t['oracle']['crash_rate'])}",
                  "", "| lambda | guarded targets | crash rate | oracle share | targets - policy | "
                  "targets - oracle | crash - policy | crash - oracle |", "|---|---|---|---|---|---|---|---|"]
        for g in t["guarded"]:
            lines.append(f"| {lam_text(g['lambda'])} | {fmt(g['mean_targets'])} | {fmt(g['crash_rate'])} | "
                         f"{fmt(g['oracle_share'])} | {fmt(g['mean_targets_minus_policy'])} | "
                         f"{fmt(g['mean_targets_minus_oracle'])} | {fmt(g['crash_rate_minus_policy'])} | "
                         f"{fmt(g['crash_rate_minus_oracle'])} |")
        lines.append("")
        plot(name, description, t, os.path.join(a.out, f"{name}.png"), len(a.runs))
        if chosen is not None and name != "unshifted":
            g = t["guarded"][chosen]
            crash_ok = g["crash_rate"][0] <= min(t["policy"]["crash_rate"][0], t["oracle"]["crash_rate"][0]) + 1e-12
            targets_ok = g["mean_targets"][0] >= max(t["policy"]["mean_targets"][0], t["oracle"]["mean_targets"][0]) - 0.1
            met += crash_ok and targets_ok
            lines += [f"At lambda {lam_text(g['lambda'])}: crash rate at or below the lower of the two: "
                      f"{'yes' if crash_ok else 'no'}; targets at or above the higher minus 0.1: "
                      f"{'yes' if targets_ok else 'no'}.", ""]
    if chosen is not None:
        g = base["guarded"][chosen]
        lines += [f"Chosen on the unshifted task: lambda {lam_text(g['lambda'])} (targets - policy "
                  f"{fmt(g['mean_targets_minus_policy'])}, oracle share {fmt(g['oracle_share'])}); "
                  f"shifts meeting both targets there: {met} of {len(CONDITIONS) - 1}.", ""]
    open(os.path.join(a.out, "guard.md"), "w").write("\n".join(lines))
    json.dump({n: t for n, t in tables.items()}, open(os.path.join(a.out, "guard.json"), "w"), indent=1)
    print("\n".join(lines))

    # One flight where the oracle takes over: the first run, the condition with the largest
    # oracle share at the chosen lambda, its first episode.
    if chosen is not None:
        lam = base["guarded"][chosen]["lambda"]
        name = max((n for n, _, _ in CONDITIONS),
                   key=lambda n: tables[n]["guarded"][chosen]["oracle_share"][0])
        flags = next(f for n, _, f in CONDITIONS if n == name)
        traj = os.path.join(a.out, "trajectory")
        subprocess.run([a.ccge, "eval", "--task", "waypoints", "--guard", a.runs[0], "--episodes",
                        "1", "--first-episode", str(a.first_episode), "--lambda", f"{lam:g}",
                        "--hold", str(a.hold), "--trajectory", traj] + flags, check=True,
                       capture_output=True)
        subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(__file__), "plot_trajectory.py"),
                        traj, "--out", os.path.join(a.out, "trajectory.png")], check=True)
        print(f"trajectory: {name}, lambda {lam_text(lam)}: {os.path.join(a.out, 'trajectory.png')}")


if __name__ == "__main__":
    main()
