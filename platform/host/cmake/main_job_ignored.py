"""ctest: what the README's main job writes is ignored by git and so by every check (the format
check lists `git ls-files -co --exclude-standard`), so the README's two commands work in either
order in one checkout.

    python3 main_job_ignored.py <ccge> <source dir> <work dir>

Reads the run directory and the plot from the README's first command, runs a tiny `ccge train`
and the plot into a scratch directory to learn every file such a run writes (and a second run
with --overwrite, which moves the first aside to DIR.replaced-1), and asks git whether each of
them, under the README's run directory and the directory a rerun moves it to, is ignored.
"""

import os
import re
import shutil
import subprocess
import sys

SKIP = 77


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def main():
    ccge, src, work = sys.argv[1:4]
    if subprocess.run(["git", "-C", src, "rev-parse"], capture_output=True).returncode != 0:
        print("skipped: the source tree is not a git checkout")
        sys.exit(SKIP)
    readme = open(os.path.join(src, "README.md")).read()
    blocks = re.findall(r"```\n(.*?)\n```", readme, re.S)
    main_job = next((b for b in blocks if " train " in b), None)
    if main_job is None:
        fail("the README has no command with `ccge train`")
    out = re.search(r"--out (\S+)", main_job).group(1)
    plot = re.search(r"plot_learning\.py (\S+)", main_job).group(1)
    if os.path.dirname(plot) != out:
        fail(f"the README's plot {plot} is not in its run directory {out}")
    shutil.rmtree(work, ignore_errors=True)
    run = os.path.join(work, "run")
    for extra in ([], ["--overwrite"]):
        r = subprocess.run([ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", "300",
                            "--eval-every", "300", "--eval-episodes", "1", "--final-episodes", "0",
                            "--out", run] + extra, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"the scratch run failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    names = sorted(os.listdir(run)) + [os.path.basename(plot), "checkpoint.bin.tmp.12345"]
    if not os.path.isdir(run + ".replaced-1"):
        fail("--overwrite did not move the scratch run aside")
    paths = [f"{d}/{n}" for d in (out, out + ".replaced-1") for n in names]
    for p in paths:
        if subprocess.run(["git", "-C", src, "check-ignore", "-q", p]).returncode != 0:
            fail(f"{p} (written by the README's main job) is not ignored by git")
    print(f"main job: {len(paths)} files under {out}/ and {out}.replaced-1/ are ignored: PASS")


if __name__ == "__main__":
    main()
