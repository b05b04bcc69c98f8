"""ctest: a training run killed with SIGKILL at random moments, and resumed after each kill,
ends exactly where an uninterrupted run ends, with no temporary file left behind.

    python3 kill_resume.py <ccge> <work dir> [kills] [seed]

The reference trains Pendulum (SAC, 64/64) for 10000 steps with a checkpoint (replay store
included) at every episode end. The killed run is the same command; it is killed at least
`kills` times (default 20): every other kill at a random moment (seeded: 2-8% of the
reference's wall time after the session starts), the rest while a
checkpoint is being written (the moment its temporary file appears). After a kill the run is
resumed from its checkpoint (a run killed before its first checkpoint starts again with
--overwrite). policy.bin, best_policy.bin, episodes.csv and eval.csv (timings aside) must equal
the reference's, and no NAME.tmp.<pid> may remain.
"""

import csv
import io
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time

# Long enough that the kills below fit before the run ends at any machine speed: the random
# moments are fractions of the uninterrupted run's wall time.
STEPS = "10000"
TIMINGS = {"steps_per_second", "train_time_s", "wall_time_s"}


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def train_cmd(ccge, out):
    return [ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", STEPS,
            "--eval-every", "1000", "--eval-episodes", "2", "--checkpoint-every", "200",
            "--final-episodes", "0", "--learning-starts", "500", "--out", out]


def temporaries(d):
    return [f for f in os.listdir(d) if re.search(r"\.tmp\.\d+$", f)] if os.path.isdir(d) else []


def eval_rows(path):
    return [{k: v for k, v in r.items() if k not in TIMINGS}
            for r in csv.DictReader(io.StringIO(open(path).read()))]


def main():
    ccge, work = sys.argv[1], sys.argv[2]
    kills_wanted = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    rng = random.Random(int(sys.argv[4]) if len(sys.argv) > 4 else 20261220)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    ref, d = os.path.join(work, "reference"), os.path.join(work, "killed")
    t0 = time.monotonic()
    r = subprocess.run(train_cmd(ccge, ref), capture_output=True, text=True)
    reference_s = time.monotonic() - t0
    if r.returncode != 0:
        fail(f"the reference run failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")

    kills = during_writes = sessions = 0
    cmd = train_cmd(ccge, d)
    while True:
        sessions += 1
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        killed = False
        if kills < kills_wanted:
            if kills % 2 == 1:  # while a checkpoint is being written
                deadline = time.monotonic() + 20
                while p.poll() is None and time.monotonic() < deadline:
                    if any(t.startswith("checkpoint.bin.tmp.") for t in temporaries(d)):
                        break
                    time.sleep(0.002)
                else:
                    deadline = None
                during = deadline is not None and p.poll() is None
            else:
                time.sleep(rng.uniform(0.02, 0.08) * reference_s)
                during = False
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
                killed = True
                kills += 1
                during_writes += during
        _, err = p.communicate(timeout=300)
        if not killed:
            if p.returncode != 0:
                fail(f"session {sessions} exited {p.returncode}:\n{err.decode()}")
            break
        if os.path.exists(os.path.join(d, "checkpoint.bin")):
            cmd = [ccge, "train", "--resume", d, "--steps", STEPS]
        else:  # killed before the first checkpoint: start again
            cmd = train_cmd(ccge, d) + ["--overwrite"]
    if kills < kills_wanted:
        fail(f"only {kills} kills before the run finished")
    for name in ("policy.bin", "best_policy.bin", "episodes.csv"):
        if open(os.path.join(d, name), "rb").read() != open(os.path.join(ref, name), "rb").read():
            fail(f"{name} differs from the uninterrupted run's after {kills} kills")
    if eval_rows(os.path.join(d, "eval.csv")) != eval_rows(os.path.join(ref, "eval.csv")):
        fail("eval.csv differs from the uninterrupted run's (timings aside)")
    left = temporaries(d)
    if left:
        fail(f"temporary files left: {left}")
    for aside in os.listdir(work):
        if aside.startswith("killed.replaced-"):
            shutil.rmtree(os.path.join(work, aside))
    print(f"kill -9 and resume: {kills} kills ({during_writes} while a checkpoint was being "
          f"written), {sessions} sessions; policy, best policy, episodes and evaluations equal "
          "the uninterrupted run's; no temporary file left: PASS")


if __name__ == "__main__":
    main()
