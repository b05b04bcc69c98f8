"""ctest: the best-policy record of checkpoints, and a checkpoint written before best-policy
tracking (run state version 1) still resumes.

    python3 checkpoint_v1_resume.py <ccge> <dir> <fixture dir>

Trains Pendulum for 2000 steps; a checkpoint with a damaged best-policy record (a step that
names no evaluation, or a policy whose own header is corrupt) is refused without touching the
run directory, and `ccge export --best` reproduces best_policy.bin from the intact checkpoint
and refuses the damaged one. Then the fixture (tests/data/checkpoint-format-1: a checkpoint of
the first format, run state version 2, at step 1400) is rewritten as a run-state-version-1 file
(the best policy record removed, lengths and CRC-32 fixed): `ccge export --best` says it has no
best, the export of its last policy is the fixture's policy.bin, and a resume to 1800 says it
tracks the best policy from step 1400 on, with best_policy.bin from an evaluation at or after
1400.
A checkpoint whose descriptor names another replay capacity (as one written by a ccge built
with another kReplayCapacity would) is refused with both capacities named, nothing changed.
"""

import json
import os
import shutil
import struct
import subprocess
import sys
import zlib

DESCRIPTOR_BYTES = 48  # kDescriptorBytes in checkpoint.hpp
HEADER = 8 + 4 + 4 + DESCRIPTOR_BYTES


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def run(cmd, expect_rc=0):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != expect_rc:
        fail(f"{' '.join(cmd)} exited {p.returncode} (expected {expect_rc}):\n{p.stdout}\n{p.stderr}")
    return p.stdout + p.stderr


def blobs(data):
    """(offset, length) of the learner, loop and run-state blobs."""
    out, at = [], HEADER
    for _ in range(3):
        (n,) = struct.unpack_from("<Q", data, at)
        out.append((at + 8, n))
        at += 8 + n
    if at != len(data) - 4:
        fail("checkpoint blobs do not fill the file")
    return out


def with_crc(body):
    """The checkpoint file for everything before its CRC-32: body and the CRC that fits it."""
    return bytes(body) + struct.pack("<I", zlib.crc32(bytes(body)))


def rebuild(data, run_state):
    (lo, ln), (po, pn), (ro, rn) = blobs(data)
    return with_crc(bytearray(data[:ro - 8]) + struct.pack("<Q", len(run_state)) + run_state)


def files(d):
    """Every file of the run directory, name to bytes."""
    return {f: open(os.path.join(d, f), "rb").read() for f in sorted(os.listdir(d))}


def main():
    ccge, d, fixture = sys.argv[1], sys.argv[2], sys.argv[3]
    shutil.rmtree(d, ignore_errors=True)
    run([ccge, "train", "--task", "pendulum", "--algo", "sac", "--steps", "2000",
         "--eval-every", "1000", "--eval-episodes", "2", "--checkpoint-every", "1000",
         "--out", d])
    ckpt = os.path.join(d, "checkpoint.bin")
    data = open(ckpt, "rb").read()
    best = open(os.path.join(d, "best_policy.bin"), "rb").read()
    (ro, rn) = blobs(data)[2]
    state = data[ro:ro + rn]
    (version,) = struct.unpack_from("<I", state, 0)
    if version != 3:
        fail(f"run state version {version}, expected 3")
    # Versions 2 and 3 end with: tracked-from i64, best step i64, u32 length, the policy bytes.
    tail = 8 + 8 + 4 + len(best)
    tracked, step, n = struct.unpack_from("<qqI", state, len(state) - tail)
    if tracked != 0 or n != len(best) or state[len(state) - len(best):] != best:
        fail("the checkpoint's best policy record is not best_policy.bin")
    print(f"version 3 checkpoint: best policy at step {step}, {n} bytes")

    # export --best writes the checkpoint's best policy, not its last. (This run's best is an
    # earlier evaluation than its last, so the two differ and the check can tell them apart.)
    last = open(os.path.join(d, "policy.bin"), "rb").read()
    if best == last:
        fail(f"best policy (step {step}) equals the last: this check needs them to differ")
    x = os.path.join(d, "x")
    out = run([ccge, "export", "--best", "--checkpoint", ckpt, "--out", x])
    if f"best evaluation at step {step}" not in out:
        fail("export --best did not name the best step:\n" + out)
    if open(os.path.join(x, "best_policy.bin"), "rb").read() != best:
        fail("export --best did not reproduce best_policy.bin")
    if os.path.exists(os.path.join(x, "policy.bin")):
        fail("export --best also wrote policy.bin")
    shutil.rmtree(x)
    print("export --best: best_policy.bin reproduced")

    # Another replay capacity in the descriptor (u32 after magic, version, descriptor length,
    # four u8 and five u32), the CRC-32 made to fit: refused, both named, nothing changes.
    capacity_at = 8 + 4 + 4 + 4 + 5 * 4
    (capacity,) = struct.unpack_from("<I", data, capacity_at)
    summary = json.load(open(os.path.join(d, "summary.json")))
    if capacity != summary["config"]["replay_capacity"]:
        fail(f"descriptor capacity {capacity} is not summary.json's "
             f"{summary['config']['replay_capacity']}")
    other = 300000 if capacity != 300000 else 500000
    body = bytearray(data[:-4])
    struct.pack_into("<I", body, capacity_at, other)
    open(ckpt, "wb").write(with_crc(body))
    before = files(d)
    out = run([ccge, "train", "--resume", d, "--steps", "3000"], expect_rc=1)
    if f"replay capacity {other} differs from this ccge's {capacity}" not in out:
        fail("another replay capacity was not named:\n" + out)
    after = files(d)
    if before != after:
        fail("the refused resume changed the run directory")
    print(f"replay capacity {other} in a checkpoint (this ccge: {capacity}): refused, "
          "directory unchanged")

    # A damaged record (its step names no evaluation) is refused; nothing changes.
    bad = bytearray(state)
    struct.pack_into("<q", bad, len(state) - tail + 8, step + 1)
    open(ckpt, "wb").write(rebuild(data, bytes(bad)))
    before = files(d)
    out = run([ccge, "train", "--resume", d, "--steps", "3000"], expect_rc=1)
    if "best policy names no evaluation" not in out:
        fail("a damaged best-policy record was not named:\n" + out)
    after = files(d)
    if before != after:
        fail("the refused resume changed the run directory")
    print("damaged best-policy record: refused, directory unchanged")

    # A best policy whose own header is damaged (the file's CRC-32 made to fit) is refused by
    # the network loader before anything in the directory is touched.
    bad = bytearray(state)
    bad[len(state) - len(best) + 12] ^= 0xFF
    open(ckpt, "wb").write(rebuild(data, bytes(bad)))
    out = run([ccge, "train", "--resume", d, "--steps", "3000"], expect_rc=1)
    if "cannot resume: the best policy" not in out:
        fail("a damaged best policy was not named:\n" + out)
    after = files(d)
    after.pop("checkpoint.bin")
    before.pop("checkpoint.bin")
    if before != after:
        fail("the refused resume changed the run directory")
    print("damaged best policy: refused, directory unchanged")

    out = run([ccge, "export", "--best", "--checkpoint", ckpt, "--out", os.path.join(d, "x")],
              expect_rc=1)
    if "ccge export: the best policy" not in out or os.path.exists(os.path.join(d, "x")):
        fail("export --best of a damaged best policy was not refused cleanly:\n" + out)
    print("damaged best policy: export --best refused")

    # Version 1: no record at all (made from the first format's version-2 fixture). export
    # --best has nothing to export (and says so); the last policy still exports.
    v1_dir = d + "-v1"
    shutil.rmtree(v1_dir, ignore_errors=True)
    shutil.copytree(fixture, v1_dir)
    ckpt = os.path.join(v1_dir, "checkpoint.bin")
    data = open(ckpt, "rb").read()
    (ro, rn) = blobs(data)[2]
    state = data[ro:ro + rn]
    (version,) = struct.unpack_from("<I", state, 0)
    best = open(os.path.join(v1_dir, "best_policy.bin"), "rb").read()
    if version != 2 or state[len(state) - len(best):] != best:
        fail(f"the fixture's run state is version {version} or does not end with its best policy")
    v1 = bytearray(state[:len(state) - (8 + 8 + 4 + len(best))])
    struct.pack_into("<I", v1, 0, 1)
    open(ckpt, "wb").write(rebuild(data, bytes(v1)))
    os.remove(os.path.join(v1_dir, "best_policy.bin"))
    x = os.path.join(d, "x")
    out = run([ccge, "export", "--best", "--checkpoint", ckpt, "--out", x], expect_rc=1)
    if "predates best-policy tracking" not in out or os.path.exists(x):
        fail("export --best of a version-1 checkpoint was not refused cleanly:\n" + out)
    run([ccge, "export", "--checkpoint", ckpt, "--out", x])
    if open(os.path.join(x, "policy.bin"), "rb").read() != open(
            os.path.join(v1_dir, "policy.bin"), "rb").read():
        fail("export of the version-1 checkpoint's last policy is not policy.bin")
    shutil.rmtree(x)
    print("version 1 checkpoint: export --best refused, export of the last policy ok")
    out = run([ccge, "train", "--resume", v1_dir, "--steps", "1800"])
    if "predates best-policy tracking" not in out or "from step 1400 on" not in out:
        fail("the resumed version-1 run did not say where best-policy tracking starts:\n" + out)
    summary = json.load(open(os.path.join(v1_dir, "summary.json")))
    bp = summary["best_policy"]
    if bp["tracked_from_step"] != 1400 or bp["step"] is None or bp["step"] < 1400:
        fail(f"best_policy after the version-1 resume: {bp}")
    steps = [int(line.split(",")[0])
             for line in open(os.path.join(v1_dir, "eval.csv")).readlines()[1:]]
    if bp["step"] not in steps:
        fail(f"best policy step {bp['step']} is not an evaluation {steps}")
    if not os.path.exists(os.path.join(v1_dir, "best_policy.bin")):
        fail("best_policy.bin missing after the resume")
    print(f"version 1 checkpoint: resumed, best policy at step {bp['step']} (tracked from 1400)")
    print("checkpoint version 1 resume: PASS")


if __name__ == "__main__":
    main()
