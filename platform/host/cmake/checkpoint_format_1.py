"""ctest: a checkpoint written by the first checkpoint format (learner state version 1, run
state version 2; tests/data/checkpoint-format-1, a Pendulum SAC run of 1400 steps with a
checkpoint without its replay store) resumes with this ccge and continues exactly as the ccge
that wrote it did.

    python3 checkpoint_format_1.py <ccge> <fixture dir> <work dir>

The fixture holds what that ccge wrote at step 1400 (checkpoint.bin, eval.csv, episodes.csv,
summary.json) and what its own `ccge train --resume DIR --steps 1800` produced from it
(resumed_policy.bin, resumed_eval.csv). This ccge resumes a copy to 1800: policy.bin must be the
same bytes and every eval.csv column but the timings the same values.
"""

import csv
import io
import shutil
import subprocess
import sys

TIMINGS = {"steps_per_second", "train_time_s", "wall_time_s"}


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def rows(text):
    return [{k: v for k, v in r.items() if k not in TIMINGS} for r in csv.DictReader(io.StringIO(text))]


def main():
    ccge, fixture, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(fixture, work)
    p = subprocess.run([ccge, "train", "--resume", work, "--steps", "1800"], capture_output=True,
                       text=True)
    if p.returncode != 0:
        fail(f"resume exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    got = open(f"{work}/policy.bin", "rb").read()
    want = open(f"{fixture}/resumed_policy.bin", "rb").read()
    if got != want:
        fail("policy.bin after the resume differs from the one the writing ccge produced")
    got_rows = rows(open(f"{work}/eval.csv").read())
    want_rows = rows(open(f"{fixture}/resumed_eval.csv").read())
    if got_rows != want_rows:
        fail(f"eval.csv differs:\n got  {got_rows}\n want {want_rows}")
    print(f"checkpoint format 1: resumed to 1800, policy.bin identical, {len(got_rows)} eval rows "
          "identical: PASS")


if __name__ == "__main__":
    main()
