#!/usr/bin/python3
"""Checks `sweep.py plan/local/gather/run-one` on tiny runs of the real ccge (ctest:
sweep_local; about 30 s on 2 cores).

  /usr/bin/python3 scripts/test_sweep_local.py PATH/TO/ccge

A 2 methods x 2 seeds sweep (pendulum SAC, hover CCGE; 400 steps): run with -j 2, run again
(all skipped), gathered; the total raised to 600 (each run resumed from its checkpoint); one run
directory deleted (gather reports it missing, exits 1; --allow-incomplete exits 0); a method
with a bad flag (reported failed with its exit code, local and gather exit 1); and a longer run
stopped by SIGTERM to sweep.py (ccge checkpoints, the run is reported interrupted, the next
`local` resumes and finishes it).
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

SWEEP = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sweep.py")


def sweep(*args, check_rc=None):
    """Runs sweep.py; returns (exit code, stdout + stderr), checking the code if asked."""
    result = subprocess.run([sys.executable, SWEEP, *args], capture_output=True, text=True)
    output = result.stdout + result.stderr
    if check_rc is not None:
        assert result.returncode == check_rc, \
            f"sweep.py {' '.join(args)}: exit {result.returncode}, want {check_rc}:\n{output}"
    return result.returncode, output


def write_manifest(path, ccge, methods, steps=400, extra=None):
    manifest = {"ccge": ccge, "steps": steps, "eval_every": 200, "eval_episodes": 2,
                "checkpoint_every": 200, "seeds": 2, "methods": methods,
                "report": {"metric": "mean_return"}}
    manifest.update(extra or {})
    with open(path, "w") as f:
        json.dump(manifest, f)


def summary(run_dir):
    with open(os.path.join(run_dir, "summary.json")) as f:
        return json.load(f)


def expect(text, *lines):
    for line in lines:
        assert line in text, f"missing {line!r} in:\n{text}"


TINY = {"sac-pendulum": ["--task", "pendulum", "--algo", "sac"],
        "ccge-hover": ["--task", "hover", "--algo", "ccge", "--hidden", "64", "--batch", "64"]}


def test_sweep(tmp, ccge):
    manifest, out = os.path.join(tmp, "tiny.json"), os.path.join(tmp, "tiny")
    write_manifest(manifest, ccge, TINY)
    _, plan = sweep("plan", manifest, out, check_rc=0)
    lines = plan.splitlines()
    assert len(lines) == 4, plan
    expect(lines[0], f"0 {out}/sac-pendulum-1 {ccge} train --steps 400 --eval-every 200 "
           "--eval-episodes 2 --checkpoint-every 200 --task pendulum --algo sac --seed 1 --out "
           f"{out}/sac-pendulum-1")
    expect(lines[3], f"3 {out}/ccge-hover-2 ", "--hidden 64 --batch 64 --seed 2")

    _, first = sweep("local", manifest, out, "-j", "2", check_rc=0)
    expect(first, "sac-pendulum-1: finished (400 steps)", "ccge-hover-2: finished (400 steps)",
           "local: 4 of 4 runs finished")
    for name in ["sac-pendulum-1", "sac-pendulum-2", "ccge-hover-1", "ccge-hover-2"]:
        s = summary(os.path.join(out, name))
        assert s["finished"] and not s["interrupted"] and s["steps_done"] == 400, s
        with open(os.path.join(out, name, "log.txt")) as f:
            expect(f.read(), "== sweep.py start at ", "== sweep.py: exit 0")
    _, again = sweep("local", manifest, out, "-j", "2", check_rc=0)
    assert again.count("skipped (already finished)") == 4, again

    _, gathered = sweep("gather", manifest, out, check_rc=0)
    expect(gathered, "gather: 4 of 4 runs finished", "| ccge-hover | hover | 2 | ",
           "| sac-pendulum | pendulum | 2 | ", "IQM at 400 [95% CI]")
    for name in ["results.md", "iqm.png", "profile.png"]:
        assert os.path.getsize(os.path.join(out, name)) > 0, name

    # A longer sweep: every run resumes from its checkpoint at 400 and goes on to 600.
    write_manifest(manifest, ccge, TINY, steps=600)
    _, longer = sweep("local", manifest, out, "-j", "2", check_rc=0)
    expect(longer, "sac-pendulum-1: finished (600 steps)", "local: 4 of 4 runs finished")
    s = summary(os.path.join(out, "ccge-hover-1"))
    assert s["steps_done"] == 600 and s["sessions"] == 2 and s["resumed_from_step"] == 400, s
    with open(os.path.join(out, "ccge-hover-1", "log.txt")) as f:
        expect(f.read(), "== sweep.py resume at ", f"train --resume {out}/ccge-hover-1 --steps 600")

    # A run directory lost: gather names it and fails, unless told to accept it.
    shutil.rmtree(os.path.join(out, "sac-pendulum-2"))
    _, lost = sweep("gather", manifest, out, check_rc=1)
    expect(lost, "missing: sac-pendulum-2 (no run directory)", "gather: 3 of 4 runs finished",
           "| sac-pendulum | pendulum | 1 | ", "[no CI: 1 seed]",
           "gather: 1 of 4 runs not finished (--allow-incomplete to accept)")
    sweep("gather", manifest, out, "--allow-incomplete", check_rc=0)
    with open(os.path.join(out, "results.md")) as f:
        expect(f.read(), "3 of 4 runs finished.", "- missing: sac-pendulum-2 (no run directory)")


def test_failure(tmp, ccge):
    manifest, out = os.path.join(tmp, "bad.json"), os.path.join(tmp, "bad")
    write_manifest(manifest, ccge, {"sac": ["--task", "pendulum", "--algo", "sac"],
                                    "bad": ["--task", "pendulum", "--algo", "nonsense"]})
    _, local = sweep("local", manifest, out, "-j", "2", check_rc=1)
    expect(local, "local: 2 of 4 runs finished", "  failed: bad-1 (exit ", "(start); log: ",
           f"log: {out}/bad-2/log.txt")
    _, gathered = sweep("gather", manifest, out, check_rc=1)
    expect(gathered, "failed: bad-1 (exit ", "failed: bad-2 (exit ", "gather: 2 of 4 runs finished",
           "| sac | pendulum | 2 | ")
    # Bad manifests are refused with the field named, exit 2.
    for fields, message in [({"seeds": 0}, '"seeds" wants a count'),
                            ({"steps": "many"}, '"steps" wants a positive whole number'),
                            ({"methods": {"x": ["--seed", "3"]}}, "--seed, --out and --resume"),
                            ({"colour": 1}, "unknown field(s) colour")]:
        write_manifest(manifest, ccge, TINY, extra=fields)
        _, refused = sweep("plan", manifest, out, check_rc=2)
        expect(refused, message)
    write_manifest(manifest, ccge, TINY)
    _, refused = sweep("run-one", manifest, out, "4", check_rc=2)
    expect(refused, "INDEX 4: the sweep has runs 0 to 3")


def test_interrupt(tmp, ccge):
    manifest, out = os.path.join(tmp, "long.json"), os.path.join(tmp, "long")
    write_manifest(manifest, ccge, {"ccge": TINY["ccge-hover"]}, steps=6000,
                   extra={"seeds": [7], "eval_every": 1000, "checkpoint_every": 0})
    local = subprocess.Popen([sys.executable, SWEEP, "local", manifest, out],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    eval_csv = os.path.join(out, "ccge-7", "eval.csv")
    deadline = time.time() + 60
    while time.time() < deadline and not (os.path.exists(eval_csv) and
                                           open(eval_csv).read().count("\n") >= 2):
        time.sleep(0.05)
    local.send_signal(signal.SIGTERM)
    output = local.communicate(timeout=60)[0]
    assert local.returncode == 1, f"exit {local.returncode}:\n{output}"
    expect(output, "ccge-7: interrupted (at step ", "local: 0 of 1 runs finished")
    s = summary(os.path.join(out, "ccge-7"))
    assert s["interrupted"] and s["steps_done"] < 6000, s
    _, gathered = sweep("gather", manifest, out, check_rc=1)
    expect(gathered, "interrupted: ccge-7 (at step ", "gather: no finished run, no table")
    _, resumed = sweep("local", manifest, out, check_rc=0)
    expect(resumed, "ccge-7: finished (6000 steps)")
    s = summary(os.path.join(out, "ccge-7"))
    assert s["sessions"] == 2 and s["steps_done"] == 6000 and not s["interrupted"], s


def main():
    if len(sys.argv) != 2 or not os.access(sys.argv[1], os.X_OK):
        sys.exit("usage: test_sweep_local.py PATH/TO/ccge")
    ccge = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        test_sweep(tmp, ccge)
        test_failure(tmp, ccge)
        test_interrupt(tmp, ccge)
    print("sweep local: PASS")


if __name__ == "__main__":
    main()
