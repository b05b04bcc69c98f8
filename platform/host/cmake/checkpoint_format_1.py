"""ctest: a checkpoint written by the first checkpoint format (learner state version 1, run
state version 2; tests/data/checkpoint-format-1, a Pendulum SAC run of 1400 steps with a
checkpoint without its replay store) resumes with this ccge and continues exactly as the ccge
that wrote it did.

    python3 checkpoint_format_1.py <ccge> <fixture dir> <work dir> [--exact-continuation]

The fixture holds what that ccge wrote at step 1400 (checkpoint.bin, eval.csv, episodes.csv,
summary.json, policy.bin) and what its own `ccge train --resume DIR --steps 1800` produced from
it (resumed_policy.bin, resumed_eval.csv). In every build:
  - `ccge export --checkpoint` of the fixture writes the fixture's policy.bin byte for byte (the
    version-1 learner state loads exactly);
  - this ccge resumes a copy to 1800 twice, to the same policy bytes, and keeps the fixture's
    evaluation rows up to 1400 as they were.
With --exact-continuation (the portable build, whose arithmetic is the writing ccge's; a
-march=native build rounds differently in its SIMD kernels), the resumed policy.bin must also
be resumed_policy.bin's bytes and every eval.csv column but the timings the same values.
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


def resume(ccge, fixture, work):
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(fixture, work)
    p = subprocess.run([ccge, "train", "--resume", work, "--steps", "1800"], capture_output=True,
                       text=True)
    if p.returncode != 0:
        fail(f"resume exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    return open(f"{work}/policy.bin", "rb").read(), rows(open(f"{work}/eval.csv").read())


def main():
    ccge, fixture, work = sys.argv[1:4]
    exact = "--exact-continuation" in sys.argv[4:]
    export_dir = work + "-export"
    shutil.rmtree(export_dir, ignore_errors=True)
    p = subprocess.run([ccge, "export", "--checkpoint", fixture, "--out", export_dir],
                       capture_output=True, text=True)
    if p.returncode != 0:
        fail(f"export exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    if open(f"{export_dir}/policy.bin", "rb").read() != open(f"{fixture}/policy.bin", "rb").read():
        fail("the policy exported from the format-1 checkpoint differs from the writer's policy.bin")

    got, got_rows = resume(ccge, fixture, work)
    again, again_rows = resume(ccge, fixture, work + "-again")
    if got != again or got_rows != again_rows:
        fail("two resumes of the same checkpoint differ")
    before = rows(open(f"{fixture}/eval.csv").read())
    if got_rows[:len(before)] != before or len(got_rows) <= len(before):
        fail("the resumed eval.csv does not keep the fixture's rows and add its own")
    what = "export identical, two resumes identical"
    if exact:
        if got != open(f"{fixture}/resumed_policy.bin", "rb").read():
            fail("policy.bin after the resume differs from the one the writing ccge produced")
        want_rows = rows(open(f"{fixture}/resumed_eval.csv").read())
        if got_rows != want_rows:
            fail(f"eval.csv differs:\n got  {got_rows}\n want {want_rows}")
        what += ", policy.bin identical to the writer's resume"
    print(f"checkpoint format 1: resumed to 1800, {what}, {len(got_rows)} eval rows: PASS")


if __name__ == "__main__":
    main()
