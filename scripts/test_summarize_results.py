#!/usr/bin/python3
"""Checks summarize_results.py on hand-made run directories (ctest: summarize_results)."""
import json
import os
import subprocess
import sys
import tempfile

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "summarize_results.py")


def write_run(root, name, targets):
    os.makedirs(os.path.join(root, name))
    with open(os.path.join(root, name, "eval.csv"), "w") as f:
        f.write("step,mean_targets,guidance_ratio\n")
        for i, t in enumerate(targets):
            f.write(f"{(i + 1) * 50000},{t},0.1\n")


def write_counted_run(root, name, targets, oracle_decisions):
    """eval.csv with the rollout counters: one decision per step, oracle_decisions cumulative."""
    os.makedirs(os.path.join(root, name))
    with open(os.path.join(root, name, "eval.csv"), "w") as f:
        f.write("step,mean_targets,decisions,oracle_decisions\n")
        for i, (t, o) in enumerate(zip(targets, oracle_decisions)):
            f.write(f"{(i + 1) * 50000},{t},{(i + 1) * 50000},{o}\n")


def write_final(root, name, targets, oracle, diff_se, file="final_eval.json", first=None):
    summary = {"episodes": 100, "policy": {"mean_targets": targets},
               "oracle": {"mean_targets": oracle},
               "policy_minus_oracle": {"mean_targets": targets - oracle, "se_targets": diff_se}}
    if first is not None:
        summary["first_episode"] = first
    with open(os.path.join(root, name, file), "w") as f:
        json.dump(summary, f)


def write_headline_run(root, name, targets, finished=True, interrupted=False, oracle=3.3,
                       steps=(100000, 200000), eval_csv=True):
    """A run directory with eval.csv (targets at steps) and summary.json as ccge train writes
    them: task waypoints, 200000 steps, the oracle's level on the same episodes."""
    os.makedirs(os.path.join(root, name))
    if eval_csv:
        with open(os.path.join(root, name, "eval.csv"), "w") as f:
            f.write("step,mean_targets,mean_return\n")
            for step, t in zip(steps, targets):
                f.write(f"{step},{t},{10 * t}\n")
    summary = {"finished": finished, "interrupted": interrupted, "steps_done": steps[-1],
               "config": {"task": "waypoints", "steps": 200000},
               "oracle": {"mean_targets": oracle}}
    with open(os.path.join(root, name, "summary.json"), "w") as f:
        json.dump(summary, f)


def headline_checks(tmp):
    """--headline on hand-made runs: the table, the oracle line, the published column, the
    figures and every run that is left out with its reason."""
    h = os.path.join(tmp, "sweep-h")
    for seed, last in enumerate([1, 2, 3, 4], 1):  # ccge: 1 at 100k, 1 2 3 4 at 200k
        write_headline_run(h, f"ccge-{seed}", [1, last])
    write_headline_run(h, "ccge-5", [1], steps=(100000,))  # finished at 100k: no 200k
    write_headline_run(h, "ccge-6", [9, 9], finished=False)
    write_headline_run(h, "ccge-7", [9, 9], interrupted=True)
    write_headline_run(h, "ccge-8", [9, 9], eval_csv=False)
    write_headline_run(h, "sac-1", [0, 0])
    write_headline_run(h, "sac-2", [0, 2.5])
    published = os.path.join(tmp, "published.json")
    with open(published, "w") as f:
        json.dump({"ccge": 3.1, "jsrl": "1.2 [0.9, 1.5]"}, f)
    curves, profile = os.path.join(tmp, "iqm.png"), os.path.join(tmp, "profile.png")
    runs = sorted(os.path.join(h, n) for n in os.listdir(h))
    out = run(*runs, extra=("--headline", "--reference", "ccge", "--published", published,
                            "--curves", curves, "--profile", profile))
    sys.path.insert(0, os.path.dirname(SCRIPT))
    import stats
    # ccge at 100k: five runs of 1 (ccge-5 included): IQM 1, interval [1, 1]. At 200k: 1 2 3 4,
    # IQM mean(2, 3) = 2.5 (its interval as stats.py gives it). P(ccge > sac) at 200k: ccge's
    # 1 2 3 4 against sac's 0 and 2.5: 1, 2 beat 0 only, 3 and 4 beat both: 6 of 8 = 0.75.
    # At 100k every ccge run (1) beats both of sac's 0: 1.
    low, high = stats.iqm_ci([1, 2, 3, 4])[1]
    p_low, p_high = stats.probability_of_improvement([1, 2, 3, 4], [0, 2.5])[1]
    expected = [
        "| method | task | seeds | IQM at 100k [95% CI] | IQM at 200k [95% CI] | "
        "P(ccge > it) at 100k [95% CI] | P(ccge > it) at 200k [95% CI] | published |",
        f"| ccge | waypoints | 5 / 4 | 1.00 [1.00, 1.00] | 2.50 [{low:.2f}, {high:.2f}] | - | - "
        "| 3.10 |",
        # sac at 200k: 0 and 2.5, IQM of two = their mean 1.25, resampled: 0, 1.25 or 2.5.
        f"| sac | waypoints | 2 | 0.00 [0.00, 0.00] | 1.25 [0.00, 2.50] | 1.00 [1.00, 1.00] | "
        f"0.75 [{p_low:.2f}, {p_high:.2f}] | - |",
        "| jsrl | - | 0 | - | - | - | - | 1.2 [0.9, 1.5] |",
        "Oracle on the same evaluation episodes (mean_targets): waypoints 3.30 (7 runs)",
        f"IQM curves: {curves}", f"Performance profiles at 200k: {profile}",
        "Not included:",
        f"- {h}/ccge-6: not finished (summary.json \"finished\": false, at step 200000 of 200000)",
        f"- {h}/ccge-7: interrupted at step 200000 of 200000 (ccge train --resume continues it)",
        f"- {h}/ccge-8: no eval.csv",
        f"- {h}/ccge-5 at 200k: no evaluation at step 200000 (its last is 100000)",
    ]
    for line in expected:
        assert line in out, f"missing {line!r} in:\n{out}"
    for png in (curves, profile):
        with open(png, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", png
    # Bad input is refused with the flag named, exit 2.
    for extra, message in [
            (("--headline", "--reference", "awac"), "--reference awac: no such group among the "
             "runs (ccge, sac)"),
            (("--headline", "--metric", "speed"), "--metric speed: no such column in "),
            (("--headline", "--published", os.path.join(tmp, "none.json")), "--published "),
            (("--curves", curves), "--curves belongs to the --headline report"),
            (("--steps", "10k"), "--steps wants positive step counts")]:
        refused = subprocess.run([sys.executable, SCRIPT, *runs, *extra],
                                 capture_output=True, text=True)
        assert refused.returncode == 2 and message in refused.stderr, (extra, refused.stderr)
    # The default report names a run without eval.csv too.
    default = run(os.path.join(h, "ccge-1"), os.path.join(h, "ccge-8"))
    assert f"Not included:\n- {h}/ccge-8: no eval.csv" in default, default


def compare_checks(tmp):
    """--compare on hand-made runs: paired by seed where the groups share seeds, Welch where
    they do not, and bad pairs refused."""
    d = os.path.join(tmp, "sweep-d")
    # Means over the last 100k (150k and 200k): x 3 and 1, y 1 and 0, z (seeds 3, 4) 2 and 4.
    for name, targets in [("x-1", [0, 0, 2, 4]), ("x-2", [0, 0, 1, 1]), ("y-1", [0, 0, 1, 1]),
                          ("y-2", [0, 0, 0, 0]), ("z-3", [0, 0, 2, 2]), ("z-4", [0, 0, 4, 4])]:
        write_run(d, name, targets)
    runs = sorted(os.path.join(d, n) for n in os.listdir(d))
    out = run(*runs, extra=("--compare", "x:y", "--compare", "z:y"))
    # x - y per seed: 2 and 1, mean 1.5, sd 0.707, SE 0.5. z against y shares no seed: means 3
    # and 0.5, Welch SE sqrt(2 / 2 + 0.5 / 2) = 1.118.
    for line in ["| x minus y | paired, 2 seeds (1-2) | 2.00 | 0.50 | +1.50 +- 0.50 (3.0 SE) |",
                 "| z minus y | unpaired (Welch), 2 and 2 seeds | 3.00 | 0.50 | +2.50 +- 1.12 "
                 "(2.2 SE) |"]:
        assert line in out, f"missing {line!r} in:\n{out}"
    for bad, message in [("x:w", "--compare x:w: no group w among the runs (x, y, z)"),
                         ("x", "--compare wants two groups A:B, got 'x'")]:
        refused = subprocess.run([sys.executable, SCRIPT, *runs, "--compare", bad],
                                 capture_output=True, text=True)
        assert refused.returncode == 2 and message in refused.stderr, (bad, refused.stderr)


def run(*dirs, extra=()):
    return subprocess.run([sys.executable, SCRIPT, *dirs, "--steps", "100000,200000", *extra],
                          check=True, capture_output=True, text=True).stdout


def main():
    with tempfile.TemporaryDirectory() as tmp:
        a, b = os.path.join(tmp, "sweep-a"), os.path.join(tmp, "sweep-b")
        # Worked by hand: ccge means over 2 seeds 0.5, 1.0, 2.0, 3.0 at 50k..200k; sac 0.5, 0,
        # 0, 1.0: ccge above at 100k and 150k and 200k (3 of 4), equal at 50k.
        write_run(a, "ccge-1", [0.0, 1.0, 2.0, 2.0])
        write_run(a, "ccge-2", [1.0, 1.0, 2.0, 4.0])
        write_run(a, "sac-1", [0.5, 0.0, 0.0, 1.0])
        write_run(b, "ccge-1", [4.0, 4.0, 4.0, 4.0])
        one = run(os.path.join(a, "ccge-1"), os.path.join(a, "ccge-2"), os.path.join(a, "sac-1"))
        expected = [
            "| ccge | 2 | 1.00 (IQM 1.00, 1.0-1.0) | 3.00 (IQM 3.00, 2.0-4.0) |",
            "ccge: peak mean 3.00 at 200k, mean over the last 100k steps 2.50; "
            "above sac at 3 of 4 evaluations (1 equal)",
            "sac: peak mean 1.00 at 200k, mean over the last 100k steps 0.50",
        ]
        for line in expected:
            assert line in one, f"missing {line!r} in:\n{one}"
        # Two sweeps: groups are kept apart, and sweep-b has no sac to compare with.
        two = run(os.path.join(a, "ccge-1"), os.path.join(a, "sac-1"), os.path.join(b, "ccge-1"))
        for line in ["sweep-a/ccge: peak mean 2.00 at 150k", "above sac at 3 of 4 evaluations",
                     "sweep-b/ccge: peak mean 4.00 at 50k, mean over the last 100k steps 4.00\n"]:
            assert line in two, f"missing {line!r} in:\n{two}"
        assert "sweep-b/ccge: peak mean 4.00 at 50k, mean over the last 100k steps 4.00;" not in two
        # Unless the baseline names one sweep's group: then every sweep is compared with it
        # (sweep-a's ccge-1, 0 1 2 2 against sac's 0.5 0 0 1, is below at 50k and above after;
        # sweep-b's 4.0 everywhere is above at all 4 evaluations).
        across = run(os.path.join(a, "ccge-1"), os.path.join(a, "sac-1"), os.path.join(b, "ccge-1"),
                     extra=("--baseline", "sweep-a/sac"))
        for line in ["sweep-a/ccge: peak mean 2.00 at 150k, mean over the last 100k steps 2.00; "
                     "above sweep-a/sac at 3 of 4 evaluations (0 equal)",
                     "sweep-b/ccge: peak mean 4.00 at 50k, mean over the last 100k steps 4.00; "
                     "above sweep-a/sac at 4 of 4 evaluations (0 equal)"]:
            assert line in across, f"missing {line!r} in:\n{across}"
        assert "sweep-a/sac: peak mean 1.00 at 200k, mean over the last 100k steps 0.50\n" in across
        # A named baseline that is not among the runs is refused, not silently left out.
        typo = subprocess.run([sys.executable, SCRIPT, os.path.join(a, "ccge-1"),
                               os.path.join(b, "ccge-1"), "--baseline", "sweep-a/sac"],
                              capture_output=True, text=True)
        assert typo.returncode == 2 and "--baseline sweep-a/sac: no such group among the runs " \
            "(sweep-a/ccge, sweep-b/ccge)" in typo.stderr, typo.stderr
        # Final policies: seed 1 is above the oracle by 1.0 > 2 x 0.1; seed 2 by 0.1 < 2 x 0.1.
        write_final(a, "ccge-1", 4.0, 3.0, 0.1)
        write_final(a, "ccge-2", 3.1, 3.0, 0.1)
        three = run(os.path.join(a, "ccge-1"), os.path.join(a, "ccge-2"), os.path.join(a, "sac-1"))
        # Lead over the oracle: 1.0 and 0.1, mean 0.55, sd sqrt(2 x 0.45^2) = 0.636, SE 0.45.
        line = "| ccge | 100 | 3.55 (IQM 3.55) | 4.00, 3.10 | 3.00 | +0.55 +- 0.45 (1.2 SE) | 1 of 2 |"
        assert line in three, f"missing {line!r} in:\n{three}"
        assert "| sac | 100" not in three
        # Best policies on held-out episodes 10-109: a table of their own.
        write_final(a, "ccge-1", 4.5, 3.1, 0.2, "best_eval.json", 10)
        write_final(a, "ccge-2", 3.5, 3.1, 0.1, "best_eval.json", 10)
        four = run(os.path.join(a, "ccge-1"), os.path.join(a, "ccge-2"))
        for line in ["| run | final policy, episodes |", "| ccge | 100 | 3.55 (IQM 3.55) |",
                     "| run | best policy, episodes |",
                     # Leads 1.4 and 0.4: mean 0.9, sd 0.707, SE 0.5.
                     "| ccge | 10-109 | 4.00 (IQM 4.00) | 4.50, 3.50 | 3.10 | +0.90 +- 0.50 (1.8 SE) "
                     "| 2 of 2 |"]:
            assert line in four, f"missing {line!r} in:\n{four}"
        # Guidance between 50k and 100k against the mean over the last 100k (150k and 200k):
        # shares (20000-10000)/50000 = 0.2, 0.1, 0.3 and 0.1; levels 2, 1, 3 and 1.5. Ranks
        # 3, 1.5, 4, 1.5 (a tie) against 3, 1, 4, 2: deviations from 2.5 give 4.5 / sqrt(4.5 x 5)
        # = +0.95. SAC, never guided, gets no line.
        c = os.path.join(tmp, "sweep-c")
        write_counted_run(c, "ccge-1", [0, 0, 2, 2], [10000, 20000, 20000, 20000])
        write_counted_run(c, "ccge-2", [0, 0, 1, 1], [5000, 10000, 10000, 10000])
        write_counted_run(c, "ccge-3", [0, 0, 3, 3], [0, 15000, 15000, 15000])
        write_counted_run(c, "ccge-4", [0, 0, 1, 2], [0, 5000, 9000, 9000])
        write_counted_run(c, "sac-1", [0, 0, 0, 0], [0, 0, 0, 0])
        five = run(*(os.path.join(c, n) for n in ["ccge-1", "ccge-2", "ccge-3", "ccge-4", "sac-1"]),
                   extra=("--guidance-window", "50000,100000"))
        line = ("ccge: guidance over 50k-100k against the mean over the last 100k, Spearman +0.95 "
                "over 4 seeds (guidance/level per seed: 0.20/2.00, 0.10/1.00, 0.30/3.00, 0.10/1.50)")
        assert line in five, f"missing {line!r} in:\n{five}"
        assert "sac: guidance" not in five, five
        # From step 0 (no decisions yet): ccge-1 took 10000 of 50000. Ranks 3, 2, 1 against
        # 2, 1, 3: deviations (1, 0, -1) and (0, -1, 1) give -1 / sqrt(2 x 2) = -0.50.
        six = run(*(os.path.join(c, n) for n in ["ccge-1", "ccge-2", "ccge-3"]),
                  extra=("--guidance-window", "0,50000"))
        assert "Spearman -0.50 over 3 seeds (guidance/level per seed: 0.20/2.00, 0.10/1.00, " \
            "0.00/3.00)" in six, six
        # A window that is not two increasing step counts is refused with its name, exit 2.
        for bad in ["50000", "a,b", "50000,10000"]:
            refused = subprocess.run([sys.executable, SCRIPT, os.path.join(c, "ccge-1"),
                                      "--guidance-window", bad], capture_output=True, text=True)
            assert refused.returncode == 2 and f"--guidance-window wants two step counts A,B " \
                f"with 0 <= A < B, got '{bad}'" in refused.stderr, refused.stderr
        compare_checks(tmp)
        headline_checks(tmp)
    print("summarize_results: ok")


if __name__ == "__main__":
    main()
