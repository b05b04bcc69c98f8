#!/usr/bin/python3
"""Checks the run directory `ccge sitl` wrote (ctest: sitl_run_files) against what `ccge train`
writes: eval.csv has ccge train's header and one row per evaluation, episodes.csv ccge train's
header and the training episodes (their lengths add up to the steps taken), summary.json the
fields scripts/plot_learning.py and readers of ccge train's summary use (and the learner flags
the run was given), policy.hpp the exported header; and plot_learning.py draws the run beside the
oracle.

Usage: scripts/test_sitl_run_files.py SITL_RUN_DIR TRAIN_RUN_DIR [--task T] [--lambda L]
                                      [--critic-lr C]
(TRAIN_RUN_DIR: a `ccge train` run, whose eval.csv and episodes.csv headers are the reference;
T, L and C the task and learner settings the run must have, given or by default.)
"""
import argparse
import csv
import json
import math
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_learning  # noqa: E402


def fail(what):
    sys.exit(f"sitl run files: FAIL: {what}")


def header(path):
    with open(path, newline="") as f:
        return next(csv.reader(f))


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    parser = argparse.ArgumentParser(usage=__doc__)
    parser.add_argument("run")
    parser.add_argument("reference")
    parser.add_argument("--task", default="hover")
    parser.add_argument("--lambda", dest="lam", type=float, default=0.2)
    parser.add_argument("--critic-lr", type=float, default=0.0003)
    args = parser.parse_args()
    run, reference = args.run, args.reference
    for name in ("eval.csv", "episodes.csv"):
        got, want = header(os.path.join(run, name)), header(os.path.join(reference, name))
        if got != want:
            fail(f"{name}'s header is {got}, ccge train's {want}")

    with open(os.path.join(run, "summary.json")) as f:
        summary = json.load(f)
    config = summary["config"]
    steps, every = config["steps"], config["eval_every"]
    evals = rows(os.path.join(run, "eval.csv"))
    if len(evals) != steps // every:
        fail(f"{len(evals)} evaluation rows for {steps} steps evaluated every {every}")
    if [int(r["step"]) for r in evals] != [every * (i + 1) for i in range(len(evals))]:
        fail("eval.csv's steps are not the evaluation points")
    last = evals[-1]
    if int(last["updates"]) != summary["target_stats"]["updates"]:
        fail("the last evaluation's updates are not the target's count at the end")
    if not math.isclose(summary["last_evaluation"]["mean_return"], float(last["mean_return"]),
                        rel_tol=1e-8):
        fail("summary.json's last evaluation is not eval.csv's last row")

    episodes = rows(os.path.join(run, "episodes.csv"))
    if not episodes:
        fail("episodes.csv has no training episode")
    ends = [int(e["step"]) for e in episodes]
    if ends != sorted(ends) or ends[-1] > steps:
        fail(f"episode end steps {ends} are not increasing within {steps}")
    if sum(int(e["length"]) for e in episodes) != ends[-1]:
        fail("the episodes' lengths do not add up to the step the last one ended at")
    for e in episodes:
        if not 0 <= int(e["oracle_steps"]) <= int(e["length"]):
            fail(f"an episode flew the oracle {e['oracle_steps']} of {e['length']} steps")
        if not math.isfinite(float(e["return"])):
            fail("an episode's return is not finite")

    oracle = summary["oracle"]
    if oracle["episodes"] != config["eval_episodes"] or not math.isfinite(oracle["mean_return"]):
        fail(f"summary.json's oracle is {oracle}")
    for key in ("task", "algo", "uncertainty", "lambda", "hidden", "batch", "replay_capacity",
                "observation_size", "seed", "training", "learner"):
        if key not in config:
            fail(f"summary.json's config has no {key}")
    # sitl_host_reference gives --lambda 0.2 --critic-lr 0.0003: ccge train's flags reach the
    # learner's configuration (the Hello the target validates); sitl_waypoints_host gives none,
    # and has ccge train --task waypoints's lambda.
    if config["task"] != args.task:
        fail(f"the run's task is {config['task']}, not {args.task}")
    learner = config["learner"]
    if abs(learner["lambda"] - args.lam) > 1e-6 or abs(config["lambda"] - args.lam) > 1e-6:
        fail(f"{args.lam} is not the run's lambda ({learner['lambda']}, {config['lambda']})")
    if abs(learner["critic_lr"] - args.critic_lr) > 1e-9:
        fail(f"{args.critic_lr} is not the run's critic_lr ({learner['critic_lr']})")
    # Waypoints counts targets: the PID oracle reaches some on the evaluation episodes.
    if args.task == "waypoints" and not oracle["mean_targets"] > 0:
        fail(f"the PID oracle reached no target on Waypoints: {oracle}")
    if summary["timing"]["wall_s"] <= 0 or summary["checks_failed"] != 0:
        fail("summary.json's timing or checks")
    with open(os.path.join(run, "policy.hpp")) as f:
        if "namespace ccge_policy" not in f.read():
            fail("policy.hpp is not the exported policy header")

    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "learning.png")
        plot_learning.main([out, run])
        if os.path.getsize(out) == 0:
            fail("plot_learning.py wrote an empty plot")
    print(f"sitl run files: PASS ({len(evals)} evaluations, {len(episodes)} training episodes)")


if __name__ == "__main__":
    main()
