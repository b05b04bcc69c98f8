#!/usr/bin/python3
"""Seed sweeps of `ccge train`: a manifest of methods x seeds, run locally or as a Slurm job
array, then gathered into the headline table (summarize_results.py --headline).

  sweep.py plan   MANIFEST OUT                 the runs, one line each: index, directory, command
  sweep.py local  MANIFEST OUT [-j N]          run them, N at a time (default 1)
  sweep.py slurm  MANIFEST OUT [--dry-run]     write OUT/slurm/ (batch script, run list, frozen
                                               manifest) and submit it with sbatch
  sweep.py run-one MANIFEST OUT INDEX [--requeue]
                                               start, resume or skip run INDEX (what local and
                                               each Slurm array task do)
  sweep.py gather MANIFEST OUT [--allow-incomplete] [--steps S1,S2] [--reference M]
                                               the state of every run, and the table of the
                                               finished ones (also OUT/results.md)
  All take --ccge PATH (the binary; default the manifest's "ccge").

The manifest (JSON; docs/sweeps.md has an example):
  "ccge"              path of the ccge binary (relative: to the current directory)
  "task"              --task of every run (a method may give its own --task)
  "steps"             --steps, the total environment steps of a run
  "eval_every", "eval_episodes", "checkpoint_every"
                      the same `ccge train` flags for every run (each optional; a method's own
                      flag wins; slurm needs checkpoint_every)
  "flags"             more `ccge train` flags for every run, a list of strings
  "seeds"             a count N (seeds 1..N) or a list of seeds
  "methods"           name -> a list of `ccge train` flags, or {"flags": [...], "seeds": ...}
                      for a method with its own seeds. Run directory: OUT/<name>-<seed>.
  "slurm"             {"cpus": 1, "mem": "2G", "time": "02:00:00", "signal_seconds": 180,
                       "max_running": 0, "sbatch_extra": ["--partition=cpu", "--account=x"],
                       "setup": ["module load gcc/12"], "python": "/usr/bin/python3"}
  "report"            {"steps": [250000, 500000], "reference": "ccge-explicit",
                       "published": "published.json", "metric": "mean_targets"}
                      (published: relative to the manifest's directory)
--seed, --out and --resume are the sweep's own; no flag list may hold them.

Each run: a directory whose summary.json says "finished": true (and not "interrupted") at the
total steps is skipped; one with checkpoint.bin is resumed (`ccge train --resume DIR --steps
TOTAL`); any other is started. ccge's stdout and stderr are appended to DIR/log.txt and the
outcome of each attempt to DIR/sweep-status.json. SIGTERM or SIGINT to sweep.py is passed to ccge
as one SIGINT: it writes a checkpoint at the end of the episode and stops; with --requeue (the
Slurm script's) the array task then asks Slurm to requeue it, and the requeued task resumes.

local prints one line per run as it ends and, at the end, every run that did not finish, with
a non-zero exit if there is one. gather prints a line per run that is not finished (missing,
failed with its exit code and the last line of its log, interrupted, not finished), a count,
and the headline table of the finished runs; non-zero exit when any run is not finished, unless
--allow-incomplete.
"""
import argparse
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
OWN_FLAGS = ("--seed", "--out", "--resume")
COMMON_FLAGS = {"task": "--task", "steps": "--steps", "eval_every": "--eval-every",
                "eval_episodes": "--eval-episodes", "checkpoint_every": "--checkpoint-every"}
MANIFEST_KEYS = set(COMMON_FLAGS) | {"ccge", "flags", "seeds", "methods", "slurm", "report"}
SLURM_KEYS = {"cpus", "mem", "time", "signal_seconds", "max_running", "sbatch_extra", "setup",
              "python"}
REPORT_KEYS = {"steps", "reference", "published", "metric"}
EXIT_INTERRUPTED = 130  # ccge train's exit after a stop request (checkpoint written)


class ManifestError(ValueError):
    """A manifest that cannot be used; the message names the field."""


# ------------------------------------------------------------------------------------------
# The manifest and its runs.

def load_manifest(path, ccge=None):
    """The manifest as a dict, checked; ccge (--ccge) replaces its "ccge"."""
    try:
        with open(path) as f:
            manifest = json.load(f)
    except (OSError, ValueError) as e:
        raise ManifestError(f"manifest {path}: {e}")
    if not isinstance(manifest, dict):
        raise ManifestError(f"manifest {path}: wants a JSON object")
    unknown = set(manifest) - MANIFEST_KEYS
    if unknown:
        raise ManifestError(f"manifest: unknown field(s) {', '.join(sorted(unknown))} "
                            f"(known: {', '.join(sorted(MANIFEST_KEYS))})")
    if ccge is not None:
        manifest["ccge"] = ccge
    if not isinstance(manifest.get("ccge"), str) or not manifest["ccge"]:
        raise ManifestError('manifest: "ccge" (the path of the ccge binary) is missing '
                            "(or give --ccge)")
    manifest["ccge"] = os.path.abspath(manifest["ccge"])
    manifest["_dir"] = os.path.dirname(os.path.abspath(path))
    check_fields(manifest)
    return manifest


def check_fields(m):
    if not isinstance(m.get("steps"), int) or isinstance(m["steps"], bool) or m["steps"] <= 0:
        raise ManifestError('manifest: "steps" wants a positive whole number of steps')
    for key in ("eval_every", "eval_episodes", "checkpoint_every"):
        if key in m and (not isinstance(m[key], int) or isinstance(m[key], bool) or m[key] < 0):
            raise ManifestError(f'manifest: "{key}" wants a whole number >= 0')
    if "task" in m and not isinstance(m["task"], str):
        raise ManifestError('manifest: "task" wants a task name')
    check_flag_list(m.get("flags", []), '"flags"')
    if not isinstance(m.get("methods"), dict) or not m["methods"]:
        raise ManifestError('manifest: "methods" wants an object, method name -> flags')
    for name, spec in m["methods"].items():
        if not re.fullmatch(r"[A-Za-z0-9._][A-Za-z0-9._-]*", name):
            raise ManifestError(f'manifest: method name "{name}" wants letters, digits, ".", '
                                '"_" and "-" only (it names run directories)')
        flags, _ = method_spec(m, name, spec)
        check_flag_list(flags, f'methods "{name}"')
    if "seeds" in m:
        seed_list(m["seeds"], '"seeds"')
    for key, known in (("slurm", SLURM_KEYS), ("report", REPORT_KEYS)):
        section = m.get(key, {})
        if not isinstance(section, dict) or set(section) - known:
            raise ManifestError(f'manifest: "{key}" wants an object with fields among '
                                f"{', '.join(sorted(known))}")


def check_flag_list(flags, where):
    if not isinstance(flags, list) or not all(isinstance(f, str) for f in flags):
        raise ManifestError(f"manifest: {where} wants a list of strings (ccge train flags)")
    for f in flags:
        if f.split("=", 1)[0] in OWN_FLAGS:
            raise ManifestError(f"manifest: {where} gives {f}: --seed, --out and --resume are "
                                "set by the sweep")


def seed_list(seeds, where):
    """A count N -> [1..N]; a list of distinct whole numbers as it is."""
    if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds > 0:
        return list(range(1, seeds + 1))
    if (isinstance(seeds, list) and seeds and len(set(seeds)) == len(seeds)
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
        return seeds
    raise ManifestError(f"manifest: {where} wants a count (seeds 1..N) or a list of distinct "
                        f"seeds, got {json.dumps(seeds)}")


def method_spec(m, name, spec):
    """(flags, seeds) of one method: a bare flag list uses the manifest's seeds."""
    if isinstance(spec, list):
        return spec, seed_list(m.get("seeds"), '"seeds"')
    if isinstance(spec, dict) and set(spec) <= {"flags", "seeds"}:
        seeds = spec.get("seeds", m.get("seeds"))
        return spec.get("flags", []), seed_list(seeds, f'methods "{name}" seeds')
    raise ManifestError(f'manifest: methods "{name}" wants a list of flags or '
                        '{"flags": [...], "seeds": ...}')


def flag_value(flags, flag):
    """The value a flag list gives flag ("--steps 5" or "--steps=5"), or None."""
    value = None
    for i, f in enumerate(flags):
        if f == flag and i + 1 < len(flags):
            value = flags[i + 1]
        elif f.startswith(flag + "="):
            value = f.split("=", 1)[1]
    return value


def runs_of(m, out):
    """Every run of the manifest, in a fixed order (methods as listed, then seeds): dicts with
    index, name, dir, total steps and the start command."""
    runs = []
    for name, spec in m["methods"].items():
        flags, seeds = method_spec(m, name, spec)
        own = m.get("flags", []) + flags
        common = []
        for key, flag in COMMON_FLAGS.items():
            if key in m and flag_value(own, flag) is None:
                common += [flag, str(m[key])]
        steps = flag_value(own, "--steps") or str(m["steps"])
        if not steps.isdigit() or int(steps) <= 0:
            raise ManifestError(f'manifest: methods "{name}": --steps {steps} is no step count')
        for seed in seeds:
            run_dir = os.path.join(os.path.abspath(out), f"{name}-{seed}")
            command = [m["ccge"], "train"] + common + own + ["--seed", str(seed), "--out", run_dir]
            runs.append({"index": len(runs), "name": f"{name}-{seed}", "method": name,
                         "dir": run_dir, "steps": int(steps), "command": command})
    return runs


def run_line(run):
    return f"{run['index']} {run['dir']} {shlex.join(run['command'])}"


# ------------------------------------------------------------------------------------------
# The state of a run directory.

def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def last_log_line(run_dir):
    """The last non-empty line of DIR/log.txt, or ""."""
    try:
        with open(os.path.join(run_dir, "log.txt"), errors="replace") as f:
            lines = [line.strip() for line in f.read().splitlines() if line.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def run_state(run, status=None):
    """(state, detail): "finished", "missing", "failed", "interrupted", "not finished" or
    "not started"; detail says more for a person. status: the last attempt's record (default:
    DIR/sweep-status.json's)."""
    d = run["dir"]
    if not os.path.isdir(d):
        return "missing", "no run directory"
    summary = read_json(os.path.join(d, "summary.json"))
    if status is None:
        status = read_json(os.path.join(d, "sweep-status.json")) or {}
    done = summary.get("steps_done") if summary else None
    if (summary and summary.get("finished") is True and summary.get("interrupted") is not True
            and isinstance(done, int) and done >= run["steps"]):
        return "finished", f"{done} steps"
    if status.get("state") == "failed":
        return "failed", (f"exit {status.get('exit_code')} ({status.get('action')}); "
                          f"log: {last_log_line(d) or '(empty)'}")
    if status.get("state") == "running":
        return "not finished", (f"running on {status.get('host')} since {status.get('since')}, "
                                f"or stopped without a word; at step {done}")
    if summary and summary.get("interrupted") is True:
        return "interrupted", f"at step {done} of {run['steps']}; run it again to resume"
    if summary or os.path.exists(os.path.join(d, "checkpoint.bin")):
        return "not finished", (f"at step {done} of {run['steps']}" if done is not None
                                else "a checkpoint, no summary")
    return "not started", "an empty run directory"


# ------------------------------------------------------------------------------------------
# Running one run: start, resume or skip.

class Stop:
    """A stop request shared by the runs of one sweep.py process: set by SIGTERM/SIGINT, it
    sends each running ccge one SIGINT (checkpoint at the episode end, exit 130)."""

    def __init__(self):
        self.requested = threading.Event()
        self._lock = threading.Lock()
        self._children = set()

    def install(self):
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self.request())

    def request(self):
        self.requested.set()
        with self._lock:
            for child in self._children:
                if child.poll() is None:
                    child.send_signal(signal.SIGINT)

    def add(self, child):
        with self._lock:
            self._children.add(child)
            if self.requested.is_set():
                child.send_signal(signal.SIGINT)

    def remove(self, child):
        with self._lock:
            self._children.discard(child)


def action_of(run):
    """("skip", None), ("resume", command) or ("start", command)."""
    state, _ = run_state(run)
    if state == "finished":
        return "skip", None
    if os.path.exists(os.path.join(run["dir"], "checkpoint.bin")):
        return "resume", [run["command"][0], "train", "--resume", run["dir"],
                          "--steps", str(run["steps"])] + run.get("runtime_flags", [])
    return "start", run["command"] + run.get("runtime_flags", [])


def write_status(run, status):
    path = os.path.join(run["dir"], "sweep-status.json")
    with open(path + ".tmp", "w") as f:
        json.dump(status, f, indent=1)
    os.replace(path + ".tmp", path)


def run_one(run, stop):
    """Start, resume or skip one run; returns (outcome, detail), outcome one of "skipped",
    "finished", "interrupted", "failed"."""
    action, command = action_of(run)
    if action == "skip":
        return "skipped", "already finished"
    if stop.requested.is_set():
        return "interrupted", "not started: the sweep was asked to stop"
    os.makedirs(run["dir"], exist_ok=True)
    started = time.time()
    with open(os.path.join(run["dir"], "log.txt"), "a") as log:
        log.write(f"== sweep.py {action} at {time.strftime('%Y-%m-%d %H:%M:%S')}: "
                  f"{shlex.join(command)}\n")
        log.flush()
        try:
            child = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        except OSError as e:
            log.write(f"== sweep.py: cannot run {command[0]}: {e}\n")
            write_status(run, {"state": "failed", "action": action, "exit_code": None,
                               "command": command, "error": str(e)})
            return "failed", f"cannot run {command[0]}: {e}"
        write_status(run, {"state": "running", "action": action, "pid": child.pid,
                           "host": os.uname().nodename, "command": command,
                           "since": time.strftime("%Y-%m-%d %H:%M:%S")})
        stop.add(child)
        try:
            code = child.wait()
        finally:
            stop.remove(child)
        log.write(f"== sweep.py: exit {code} after {time.time() - started:.0f} s\n")
    state, detail = run_state(run, status={})  # from the run's own files only
    if code == 0 and state == "finished":
        outcome = "finished"
    elif code == EXIT_INTERRUPTED and state in ("interrupted", "not finished"):
        outcome = "interrupted"
    else:
        outcome = "failed"
        detail = f"exit {code} ({action}); log: {last_log_line(run['dir']) or '(empty)'}"
    write_status(run, {"state": outcome, "action": action, "exit_code": code,
                       "command": command, "seconds": round(time.time() - started, 1)})
    return outcome, detail


def request_requeue():
    """Asks Slurm to requeue this array task (it then resumes from its checkpoint)."""
    job = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    target = f"{job[0]}_{job[1]}" if all(job) else os.environ.get("SLURM_JOB_ID")
    if not target:
        print("sweep.py: --requeue outside a Slurm job: nothing to requeue", file=sys.stderr)
        return
    print(f"sweep.py: requeueing {target}", flush=True)
    subprocess.run(["scontrol", "requeue", target], check=False)


# ------------------------------------------------------------------------------------------
# Subcommands.

def cmd_plan(m, out, args):
    for run in runs_of(m, out):
        print(run_line(run))
    return 0


def cmd_run_one(m, out, args):
    runs = runs_of(m, out)
    if not 0 <= args.index < len(runs):
        raise ManifestError(f"INDEX {args.index}: the sweep has runs 0 to {len(runs) - 1}")
    run = runs[args.index]
    stop = Stop()
    stop.install()
    outcome, detail = run_one(run, stop)
    print(f"{run['name']}: {outcome} ({detail})", flush=True)
    if outcome == "interrupted" and args.requeue:
        request_requeue()
    return {"finished": 0, "skipped": 0, "interrupted": EXIT_INTERRUPTED}.get(outcome, 1)


def cmd_local(m, out, args):
    if args.jobs < 1:
        raise ManifestError(f"-j {args.jobs}: wants at least 1 run at a time")
    runs = runs_of(m, out)
    if args.jobs > 1:  # the runs share the machine's cores: each update on one thread
        for run in runs:
            run["runtime_flags"] = ["--update-threads", "1"]
    stop = Stop()
    stop.install()
    results = {}
    print_lock = threading.Lock()

    def one(run):
        outcome, detail = run_one(run, stop)
        results[run["index"]] = (outcome, detail)
        with print_lock:
            print(f"[{len(results)}/{len(runs)}] {run['name']}: {outcome} ({detail})", flush=True)

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        list(pool.map(one, runs))
    bad = [(runs[i], results[i]) for i in sorted(results)
           if results[i][0] not in ("finished", "skipped")]
    done = len(runs) - len(bad)
    print(f"local: {done} of {len(runs)} runs finished in {os.path.abspath(out)}")
    for run, (outcome, detail) in bad:
        print(f"  {outcome}: {run['name']} ({detail}); log: {run['dir']}/log.txt")
    return 1 if bad else 0


def sbatch_time(value):
    """"time" as sbatch's --time: a number of minutes or a text like "02:00:00"."""
    if isinstance(value, int) and not isinstance(value, bool) and value > 0:
        return str(value)
    if isinstance(value, str) and value.strip():
        return value
    raise ManifestError(f'manifest: slurm "time" wants minutes or "HH:MM:SS", got {value!r}')


def batch_script(m, out, runs, frozen):
    """The job-array batch script: one array task per run, each `sweep.py run-one`."""
    s = m.get("slurm", {})
    signal_seconds = s.get("signal_seconds", 180)
    array = f"0-{len(runs) - 1}" + (f"%{s['max_running']}" if s.get("max_running") else "")
    slurm_dir = os.path.join(out, "slurm")
    lines = ["#!/bin/bash",
             "#SBATCH --job-name=ccge-sweep",
             f"#SBATCH --array={array}",
             f"#SBATCH --cpus-per-task={int(s.get('cpus', 1))}",
             f"#SBATCH --mem={s.get('mem', '2G')}",
             f"#SBATCH --time={sbatch_time(s.get('time', '02:00:00'))}",
             "#SBATCH --requeue",
             f"#SBATCH --signal=B:TERM@{int(signal_seconds)}",
             "#SBATCH --open-mode=append",
             f"#SBATCH --output={slurm_dir}/task-%a.out"]
    extra = s.get("sbatch_extra", [])
    if not isinstance(extra, list) or not all(isinstance(e, str) for e in extra):
        raise ManifestError('manifest: slurm "sbatch_extra" wants a list of sbatch options')
    lines += [f"#SBATCH {e}" for e in extra]
    lines += ["# One array task per line of runs.txt (its first field is the task's index).",
              "# A run that is already finished is skipped, one with a checkpoint resumed.",
              'echo "task $SLURM_ARRAY_TASK_ID on $(hostname) at $(date), restart '
              '${SLURM_RESTART_COUNT:-0}"']
    setup = s.get("setup", [])
    if not isinstance(setup, list) or not all(isinstance(e, str) for e in setup):
        raise ManifestError('manifest: slurm "setup" wants a list of shell lines')
    lines += setup
    python = s.get("python", sys.executable)
    lines.append(f"exec {shlex.quote(python)} {shlex.quote(os.path.join(HERE, 'sweep.py'))} "
                 f"run-one --requeue {shlex.quote(frozen)} {shlex.quote(out)} "
                 '"$SLURM_ARRAY_TASK_ID"')
    return "\n".join(lines) + "\n"


def frozen_manifest(m):
    """The manifest as the array tasks read it: the binary's absolute path, no --ccge needed,
    and the published file's absolute path."""
    frozen = {k: v for k, v in m.items() if not k.startswith("_")}
    report = dict(frozen.get("report", {}))
    if "published" in report:
        report["published"] = os.path.join(m["_dir"], report["published"])
        frozen["report"] = report
    return frozen


def cmd_slurm(m, out, args):
    if not m.get("checkpoint_every"):
        raise ManifestError('manifest: slurm wants "checkpoint_every" (steps between '
                            "checkpoints) so that a requeued task loses little")
    if not os.access(m["ccge"], os.X_OK):
        raise ManifestError(f'manifest: "ccge" {m["ccge"]} is not an executable file')
    out = os.path.abspath(out)
    slurm_dir = os.path.join(out, "slurm")
    os.makedirs(slurm_dir, exist_ok=True)
    frozen = os.path.join(slurm_dir, "manifest.json")
    with open(frozen, "w") as f:
        json.dump(frozen_manifest(m), f, indent=1)
    runs = runs_of(load_manifest(frozen), out)
    with open(os.path.join(slurm_dir, "runs.txt"), "w") as f:
        f.write("".join(run_line(r) + "\n" for r in runs))
    script = os.path.join(slurm_dir, "sweep.sbatch")
    with open(script, "w") as f:
        f.write(batch_script(m, out, runs, frozen))
    print(f"slurm: {len(runs)} array tasks; batch script {script}, run list "
          f"{slurm_dir}/runs.txt, task logs {slurm_dir}/task-<index>.out")
    if args.dry_run:
        print(f"slurm: not submitted (--dry-run); submit with: sbatch {script}")
        return 0
    result = subprocess.run(["sbatch", "--parsable", script], capture_output=True, text=True)
    if result.returncode != 0:
        print(f"slurm: sbatch failed (exit {result.returncode}): {result.stderr.strip()}",
              file=sys.stderr)
        return 1
    job = result.stdout.strip().split(";")[0]
    with open(os.path.join(slurm_dir, "jobs.txt"), "a") as f:
        f.write(job + "\n")
    print(f"slurm: submitted job {job}")
    return 0


def report_settings(m, args, runs):
    """The gather table's steps, reference, published figures and metric: the command line's,
    else the manifest's "report", else the total steps and no reference."""
    r = m.get("report", {})
    if args.steps:
        steps = [int(s) for s in args.steps.split(",")]
    else:
        steps = r.get("steps") or sorted({run["steps"] for run in runs})
    if not all(isinstance(s, int) and s > 0 for s in steps):
        raise ManifestError(f'manifest: report "steps" wants step counts, got {steps}')
    reference = args.reference or r.get("reference")
    published = r.get("published")
    if published:
        published = os.path.join(m["_dir"], published)
    return steps, reference, published, r.get("metric", "mean_targets")


def cmd_gather(m, out, args):
    runs = runs_of(m, out)
    states = [(run, *run_state(run)) for run in runs]
    finished = [run for run, state, _ in states if state == "finished"]
    for run, state, detail in states:
        if state != "finished":
            print(f"{state}: {run['name']} ({detail})")
    print(f"gather: {len(finished)} of {len(runs)} runs finished")
    if not finished:
        print("gather: no finished run, no table")
        return 1
    import summarize_results  # numpy, scipy: only gather needs them
    steps, reference, published, metric = report_settings(m, args, runs)
    if reference is not None and reference not in m["methods"]:
        raise ManifestError(f"reference {reference}: not a method of the manifest "
                            f"({', '.join(m['methods'])})")
    if reference is not None and not any(r["method"] == reference for r in finished):
        print(f"gather: the reference {reference} has no finished run: no P column")
        reference = None
    out = os.path.abspath(out)
    table = summarize_results.headline_report(
        [r["dir"] for r in finished], steps, metric, reference,
        summarize_results.read_published(published) if published else None,
        curves=os.path.join(out, "iqm.png"), profile=os.path.join(out, "profile.png"))
    lines = [f"{state}: {run['name']} ({detail})" for run, state, detail in states
             if state != "finished"]
    text = (f"{len(finished)} of {len(runs)} runs finished.\n"
            + "".join(f"- {line}\n" for line in lines) + "\n" + table)
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write(text)
    print()
    print(table, end="")
    print(f"gather: wrote {os.path.join(os.path.abspath(out), 'results.md')}")
    if len(finished) < len(runs) and not args.allow_incomplete:
        print(f"gather: {len(runs) - len(finished)} of {len(runs)} runs not finished "
              "(--allow-incomplete to accept)")
        return 1
    return 0


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    parsers = {}
    for name, text in [("plan", "print the runs"), ("local", "run them here"),
                       ("slurm", "submit them as a Slurm job array"),
                       ("run-one", "start, resume or skip one run"),
                       ("gather", "the state of every run and the table of the finished")]:
        p = sub.add_parser(name, help=text)
        p.add_argument("manifest")
        p.add_argument("out", help="the sweep's directory (run directories OUT/<method>-<seed>)")
        p.add_argument("--ccge", help="the ccge binary (default: the manifest's \"ccge\")")
        parsers[name] = p
    parsers["local"].add_argument("-j", "--jobs", type=int, default=1, help="runs at a time")
    parsers["slurm"].add_argument("--dry-run", action="store_true",
                                  help="write the batch script, do not submit it")
    parsers["run-one"].add_argument("index", type=int)
    parsers["run-one"].add_argument("--requeue", action="store_true",
                                    help="in a Slurm job: requeue it when the run is interrupted")
    parsers["gather"].add_argument("--allow-incomplete", action="store_true",
                                   help="exit 0 even when some runs are not finished")
    parsers["gather"].add_argument("--steps", help="steps of the table (default: the "
                                   "manifest's report steps, else the total)")
    parsers["gather"].add_argument("--reference", help="the method of the P(reference > it) "
                                   "column (default: the manifest's report reference)")
    return ap, ap.parse_args(argv)


def main(argv=None):
    ap, args = parse_args(argv)
    commands = {"plan": cmd_plan, "local": cmd_local, "slurm": cmd_slurm,
                "run-one": cmd_run_one, "gather": cmd_gather}
    try:
        m = load_manifest(args.manifest, args.ccge)
        return commands[args.command](m, args.out, args)
    except ValueError as e:  # ManifestError, and summarize_results' errors
        print(f"sweep.py {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
