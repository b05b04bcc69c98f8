"""ctest: what a hostile user can hand `ccge` is refused clearly, and nothing is lost.

    python3 bad_input.py <ccge> <work dir>

1. Every numeric flag of `ccge train` (read from its --help) refuses an empty value, text, and
   what its type cannot hold (NaN and infinity for reals, fractions for integers, a sign and
   2^64 for seeds), with the flag's name in the message, before anything is written.
2. A run directory that holds a run is refused by a new run (exit 2, the ways forward named,
   every file unchanged); --overwrite moves it aside to DIR.replaced-1 first, intact.
3. Temporary files left by a process that no longer runs are removed at the next start; one of
   a running process is kept.
4. A checkpoint or policy that is a FIFO, a link to /dev/zero, or larger than such a file can
   be is refused at once by resume, export and eval, naming the reason.
5. A damaged summary.json beside a policy makes `ccge eval` refuse or accept exactly as a
   strict JSON reading says it should, and never echoes raw bytes.
6. SIGTERM stops a run at the next episode end with a final checkpoint (exit 130,
   "interrupted" in summary.json, resumable); a second signal ends it at once; neither leaves
   a temporary file.
"""

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def run(cmd, timeout=120):
    p = subprocess.run(cmd, capture_output=True, timeout=timeout)
    return p.returncode, p.stdout.decode("utf-8", "replace") + p.stderr.decode("utf-8", "replace")


def digest(d):
    """Every file of d (recursively), name to sha256."""
    out = {}
    for root, _, files in os.walk(d):
        for f in files:
            path = os.path.join(root, f)
            out[os.path.relpath(path, d)] = hashlib.sha256(open(path, "rb").read()).hexdigest()
    return out


def temporaries(d):
    return [f for f in os.listdir(d) if re.search(r"\.tmp\.\d+$", f)]


TINY = ["train", "--task", "pendulum", "--algo", "sac", "--steps", "400", "--eval-every", "200",
        "--eval-episodes", "1", "--final-episodes", "0", "--no-replay-in-checkpoint"]


def check_flags(ccge, work):
    _, help_text = run([ccge, "train", "--help"])
    flags = re.findall(r"^\s+(--[a-z-]+) (REAL|INT|UINT64)", help_text, re.M)
    if len(flags) < 25:
        fail(f"found only {len(flags)} numeric flags in --help:\n{help_text}")
    bad = {"REAL": ["", "abc", "nan", "inf", "-inf", "1e999", "0.5x"],
           "INT": ["", "abc", "1.5", "1e3", "99999999999999999999"],
           "UINT64": ["", "abc", "-1", "18446744073709551616", "1.5", "+3"]}
    out = os.path.join(work, "never-created")
    checked = 0
    for flag, kind in flags:
        for value in bad[kind]:
            rc, text = run([ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", "10",
                            flag, value, "--out", out])
            if rc == 0 or flag not in text:
                fail(f"{flag} {value!r}: exit {rc}, message does not name the flag:\n{text}")
            if os.path.exists(out):
                fail(f"{flag} {value!r}: the run directory was created")
            checked += 1
    print(f"flags: {len(flags)} numeric flags, {checked} bad values refused by name")


def check_run_directory(ccge, work):
    d = os.path.join(work, "run")
    rc, text = run([ccge] + TINY + ["--out", d])
    if rc != 0:
        fail(f"the first run failed ({rc}):\n{text}")
    before = digest(d)
    rc, text = run([ccge] + TINY + ["--seed", "2", "--out", d])
    if rc != 2 or "holds a run" not in text or "--resume" not in text or "--overwrite" not in text:
        fail(f"a second run into a run directory: exit {rc}:\n{text}")
    if digest(d) != before:
        fail("the refused run changed the run directory")
    rc, text = run([ccge] + TINY + ["--seed", "2", "--overwrite", "--out", d])
    aside = d + ".replaced-1"
    if rc != 0 or aside not in text:
        fail(f"--overwrite: exit {rc}:\n{text}")
    if digest(aside) != before:
        fail("--overwrite did not keep the old run intact in " + aside)
    if json.load(open(os.path.join(d, "summary.json")))["config"]["seed"] != 2:
        fail("--overwrite did not start the new run in the directory")
    print("run directory: a run is refused, --overwrite moves it aside intact")
    return d


def check_stale_temporaries(ccge, d):
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = os.path.join(d, f"checkpoint.bin.tmp.{dead.pid}")
    live = os.path.join(d, f"checkpoint.bin.tmp.{os.getpid()}")
    for path in (stale, live):
        open(path, "wb").write(b"x" * 1000)
    rc, text = run([ccge, "train", "--resume", d, "--steps", "600"])
    if rc != 0 or "removed 1 temporary file" not in text:
        fail(f"resume with a stale temporary file: exit {rc}:\n{text}")
    if os.path.exists(stale) or not os.path.exists(live):
        fail("the stale temporary file was not removed, or the live one was")
    os.remove(live)
    print("temporary files: a dead process's removed, a running one's kept")


def check_special_files(ccge, work, d):
    policy = os.path.join(d, "policy.bin")
    cases = []
    fifo_dir = os.path.join(work, "fifo")
    shutil.copytree(d, fifo_dir)
    for name in ("checkpoint.bin", "policy.bin"):
        os.remove(os.path.join(fifo_dir, name))
        os.mkfifo(os.path.join(fifo_dir, name))
    cases.append(("FIFO", fifo_dir, "not a regular file"))
    link_dir = os.path.join(work, "link")
    shutil.copytree(d, link_dir)
    for name in ("checkpoint.bin", "policy.bin"):
        os.remove(os.path.join(link_dir, name))
        os.symlink("/dev/zero", os.path.join(link_dir, name))
    cases.append(("link to /dev/zero", link_dir, "not a regular file"))
    big_dir = os.path.join(work, "big")
    shutil.copytree(d, big_dir)
    for name, size in (("checkpoint.bin", (4 << 30) + 1), ("policy.bin", (64 << 20) + 1)):
        with open(os.path.join(big_dir, name), "r+b") as f:
            f.truncate(size)  # sparse: nothing is written
    cases.append(("larger than such a file can be", big_dir, "more than such a file can be"))
    for what, where, why in cases:
        for cmd in ([ccge, "train", "--resume", where, "--steps", "800"],
                    [ccge, "export", "--checkpoint", where, "--out", os.path.join(work, "x")],
                    [ccge, "eval", "--task", "pendulum", "--policy", os.path.join(where, "policy.bin"),
                     "--episodes", "1"]):
            start = time.monotonic()
            try:
                rc, text = run(cmd, timeout=20)
            except subprocess.TimeoutExpired:
                fail(f"{what}: {' '.join(cmd[:2])} hung")
            if rc == 0 or why not in text or time.monotonic() - start > 10:
                fail(f"{what}: {' '.join(cmd[:2])} exit {rc}:\n{text}")
    print(f"special files: FIFO, /dev/zero link and oversized files refused at once")
    del policy


def strict_task(data):
    """What a strict JSON reading says of a summary: the task name, or None to refuse."""
    try:
        text = data.decode("utf-8")
        j = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    except (UnicodeDecodeError, ValueError):
        return None
    if not isinstance(j, dict) or not isinstance(j.get("config"), dict):
        return None
    c = j["config"]
    if not isinstance(c.get("task"), str) or c["task"] not in ("waypoints", "hover", "pendulum"):
        return None
    if "observation_size" in c:
        o = c["observation_size"]
        if not isinstance(o, int) or isinstance(o, bool) or o < 1:
            return None
    return c["task"]


def check_summaries(ccge, work, d):
    good = open(os.path.join(d, "summary.json"), "rb").read()
    e = os.path.join(work, "summaries")
    os.makedirs(e)
    shutil.copy(os.path.join(d, "policy.bin"), e)
    variants = [b"", b"{", b"[]", b"null", b'{"config": 5}', b'{"config": {}}',
                b'{"config": {"task": 7}}', b'{"config": {"task": "hovers"}}',
                b'{"config": {"task": "pend\xff\xfeulum"}}', b'{"config": {"task": "x\x01\x1b[31m"}}',
                b'{"config": {"task": "pendulum", "observation_size": "3"}}',
                b'{"config": {"task": "pendulum", "observation_size": -1}}',
                b'{"config": {"task": "pendulum"}}', b'{"config": {"task": "hover"}}']
    # A NUL after the document (nlohmann-json's lexer takes a NUL for the end of the input).
    variants += [good + b"\x00", good.rstrip() + b"\x00", good + b"\x00{\"config\": 5}"]
    variants += [good[:n] for n in range(0, len(good), max(1, len(good) // 40))]
    for i in range(0, len(good), max(1, len(good) // 60)):
        for b in (b"\x00", b"}", b'"', b"\xff"):
            variants.append(good[:i] + b + good[i + 1:])
    refused = accepted = 0
    for v in variants:
        open(os.path.join(e, "summary.json"), "wb").write(v)
        p = subprocess.run([ccge, "eval", "--task", "pendulum", "--policy", os.path.join(e, "policy.bin"),
                            "--episodes", "1", "--no-oracle"], capture_output=True, timeout=60)
        task = strict_task(v)
        want_ok = task == "pendulum"
        if (p.returncode == 0) != want_ok:
            fail(f"summary {v[:80]!r}: exit {p.returncode}, a strict reading says "
                 f"{'accept' if want_ok else 'refuse'}:\n{p.stderr.decode('utf-8', 'replace')}")
        if any(c >= 0x80 or (c < 0x20 and c != 0x0A) for c in p.stderr + p.stdout):
            fail(f"summary {v[:80]!r}: raw bytes in the output: {p.stderr!r}")
        if p.returncode != 0 and b"summary" not in p.stderr:
            fail(f"summary {v[:80]!r}: the refusal does not name summary.json: {p.stderr!r}")
        refused += p.returncode != 0
        accepted += p.returncode == 0
    print(f"summary.json: {len(variants)} damaged variants, {refused} refused, {accepted} accepted "
          "(each as a strict JSON reading says)")


def check_sigterm(ccge, work):
    d = os.path.join(work, "sigterm")
    cmd = [ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", "200000",
           "--eval-every", "100000", "--checkpoint-every", "0", "--final-episodes", "0",
           "--out", d]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    time.sleep(3)
    p.send_signal(signal.SIGTERM)
    out, _ = p.communicate(timeout=60)
    s = json.load(open(os.path.join(d, "summary.json")))
    if p.returncode != 130 or not s["interrupted"] or s["finished"]:
        fail(f"SIGTERM: exit {p.returncode}, summary {s['interrupted']=} {s['finished']=}:\n"
             f"{out.decode()}")
    if temporaries(d):
        fail(f"SIGTERM left temporary files: {temporaries(d)}")
    step = s["paths"]["checkpoint_step"]
    rc, text = run([ccge, "train", "--resume", d, "--steps", str(step + 400)])
    if rc != 0:
        fail(f"resume after SIGTERM: exit {rc}:\n{text}")
    print(f"SIGTERM: stopped at step {step} with a checkpoint, resumed")
    # A second signal while the final checkpoint (19 MB with the replay store) is written.
    for delay in (0.0, 0.02, 0.05, 0.1):
        d2 = os.path.join(work, f"sigterm-twice-{delay}")
        p = subprocess.Popen(cmd[:-1] + [d2], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(2)
        p.send_signal(signal.SIGTERM)
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=60)
        if p.returncode not in (130, 128 + signal.SIGTERM):
            fail(f"two SIGTERMs: exit {p.returncode}")
        if temporaries(d2):
            fail(f"two SIGTERMs ({delay} s apart) left temporary files: {temporaries(d2)}")
    print("two SIGTERMs: no temporary file left")


def main():
    ccge, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    check_flags(ccge, work)
    d = check_run_directory(ccge, work)
    check_stale_temporaries(ccge, d)
    check_special_files(ccge, work, d)
    check_summaries(ccge, work, d)
    check_sigterm(ccge, work)
    print("bad input: PASS")


if __name__ == "__main__":
    main()
