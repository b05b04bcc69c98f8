"""ctest: the guard end to end: `ccge train` writes guard.bin/.hpp, `ccge export` reproduces
them from the checkpoint, and `ccge eval --guard` flies the policy alone, the oracle alone and
the guarded policy on the same episodes.

    python3 guard_eval.py <ccge> <waypoints run dir> <work dir>

Checks: export of the run's checkpoint writes the same guard.bin bytes; with lambda 1e30 the
guard never hands over, so the guarded flights equal the policy's episode by episode; with
lambda 0 it hands over wherever the oracle looks better, and its oracle share is positive;
shifts are applied (a strong wind changes the flights) and bad ones refused by flag; a guard
of another task, and a damaged guard file, are refused; the trajectories are written.
"""

import json
import os
import shutil
import subprocess
import sys


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def run(cmd, expect=0):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != expect:
        fail(f"{' '.join(cmd)}: exit {p.returncode} (expected {expect}):\n{p.stdout}\n{p.stderr}")
    return p.stdout + p.stderr


def main():
    ccge, run_dir, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    guard = os.path.join(run_dir, "guard.bin")
    for f in ("guard.bin", "guard.hpp"):
        if not os.path.exists(os.path.join(run_dir, f)):
            fail(f"ccge train wrote no {f}")
    x = os.path.join(work, "export")
    run([ccge, "export", "--checkpoint", run_dir, "--out", x])
    if open(os.path.join(x, "guard.bin"), "rb").read() != open(guard, "rb").read():
        fail("export's guard.bin differs from training's")
    print("export: guard.bin reproduced from the checkpoint")

    out = os.path.join(work, "eval.json")
    run([ccge, "eval", "--task", "waypoints", "--guard", run_dir, "--episodes", "4",
         "--lambda", "1e30,0", "--hold", "3", "--json", out, "--trajectory",
         os.path.join(work, "trajectory")])
    j = json.load(open(out))
    never, eager = j["guarded"]
    for key in ("mean_targets", "mean_return", "crash_rate"):
        if never[key] != j["policy"][key]:
            fail(f"lambda 1e30: guarded {key} {never[key]} is not the policy's {j['policy'][key]}")
    if never["oracle_share"] != 0 or never["minus_policy"]["se_return"] != 0:
        fail(f"lambda 1e30 handed over: {never}")
    if not eager["oracle_share"] > 0:
        fail(f"lambda 0 never handed over: {eager}")
    print(f"eval --guard: lambda 1e30 flies as the policy; lambda 0 hands {eager['oracle_share']:.0%} "
          "of the steps to the oracle")
    for f in ("trajectory.csv", "policy_trajectory.csv", "oracle_trajectory.csv", "targets.csv"):
        if not os.path.exists(os.path.join(work, "trajectory", f)):
            fail(f"--trajectory wrote no {f}")
    header = open(os.path.join(work, "trajectory", "trajectory.csv")).readline()
    if not header.strip().endswith("pilot,k"):
        fail(f"trajectory.csv has no pilot column: {header}")

    windy = os.path.join(work, "windy.json")
    run([ccge, "eval", "--task", "waypoints", "--guard", guard, "--episodes", "4", "--wind-speed",
         "3", "--wind-direction", "1.57", "--json", windy, "--trajectory",
         os.path.join(work, "windy")])
    w = json.load(open(windy))
    calm_path = open(os.path.join(work, "trajectory", "oracle_trajectory.csv")).read()
    windy_path = open(os.path.join(work, "windy", "oracle_trajectory.csv")).read()
    if w["shift"]["wind_speed"] != 3 or calm_path == windy_path:
        fail(f"the wind shift was not applied: {w['shift']}")
    for bad in (["--weak-motor", "7"], ["--mass-scale", "0"], ["--wind-speed", ""],
                ["--noise-euler", "nan"]):
        text = run([ccge, "eval", "--task", "waypoints", "--guard", guard, "--episodes", "1"] + bad,
                   expect=2)
        if bad[0] not in text:
            fail(f"{bad}: the refusal does not name the flag:\n{text}")
    print("shifts: applied, and bad values refused by flag")

    text = run([ccge, "eval", "--task", "hover", "--guard", guard, "--episodes", "1"], expect=1)
    if "refusing" not in text:
        fail("a waypoints guard flown on hover was not refused:\n" + text)
    damaged = os.path.join(work, "damaged.bin")
    data = bytearray(open(guard, "rb").read())
    data[len(data) // 2] ^= 0x40
    open(damaged, "wb").write(bytes(data))
    text = run([ccge, "eval", "--task", "waypoints", "--guard", damaged, "--episodes", "1"],
               expect=1)
    if "checksum" not in text and "corrupt" not in text:
        fail("a damaged guard file was not refused as corrupt:\n" + text)
    print("refused: a guard of another task, a damaged guard file")
    print("guard end to end: PASS")


if __name__ == "__main__":
    main()
