"""ctest: a run whose disk fills up fails loudly, and its last good checkpoint survives.

    python3 disk_full.py <ccge> <work dir>

A 30 MB tmpfs (mounted here; the test is skipped, exit 77, where it may not mount one) holds a
Pendulum run whose checkpoints (with the replay store) take ~19 MB: the first fits, the next
cannot be written beside it. The run must end with exit 1, say the checkpoint was not written
and why, and say the run's files are incomplete; summary.json, where it could be written, must
not claim the run finished. The checkpoint on the tmpfs must still be the first one, whole:
copied to a disk with room, it resumes.
"""

import json
import os
import shutil
import subprocess
import sys

SKIP = 77


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def main():
    ccge, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    mnt = os.path.join(work, "small-disk")
    os.makedirs(mnt)
    m = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=30m", "tmpfs", mnt],
                       capture_output=True, text=True)
    if m.returncode != 0:
        print(f"skipped: cannot mount a tmpfs here ({m.stderr.strip()})")
        sys.exit(SKIP)
    try:
        d = os.path.join(mnt, "run")
        p = subprocess.run([ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", "3000",
                            "--eval-every", "1000", "--eval-episodes", "1", "--checkpoint-every",
                            "400", "--final-episodes", "0", "--out", d],
                           capture_output=True, text=True, timeout=300)
        out = p.stdout + p.stderr
        if p.returncode != 1:
            fail(f"the run ended with exit {p.returncode}, not 1:\n{out}")
        if "checkpoint not written" not in out or "No space left on device" not in out:
            fail("the run did not say its checkpoint could not be written, and why:\n" + out)
        if "files are incomplete" not in out:
            fail("the run did not say its files are incomplete:\n" + out)
        summary = os.path.join(d, "summary.json")
        if os.path.exists(summary):
            s = json.load(open(summary))
            if s.get("finished") or s.get("files_complete", True):
                fail(f"summary.json claims a complete run: finished {s.get('finished')}, "
                     f"files_complete {s.get('files_complete')}")
        copy = os.path.join(work, "copy")
        shutil.copytree(d, copy)
        r = subprocess.run([ccge, "train", "--resume", copy, "--steps", "1200"],
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or "resumed from the checkpoint at step 400" not in r.stdout:
            fail(f"the surviving checkpoint did not resume from step 400 ({r.returncode}):\n"
                 f"{r.stdout}\n{r.stderr}")
        print("disk full: exit 1, named, incomplete; the last good checkpoint (step 400) resumes: "
              "PASS")
    finally:
        subprocess.run(["umount", mnt])


if __name__ == "__main__":
    main()
