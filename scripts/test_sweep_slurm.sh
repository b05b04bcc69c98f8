#!/usr/bin/env bash
# A real Slurm on this machine for `sweep.py slurm` and `sweep.py gather` (ctest: sweep_slurm,
# label slurm; about a minute).
#   bash scripts/test_sweep_slurm.sh PATH/TO/ccge
# Starts its own munged (its own key and socket), slurmctld and slurmd on 127.0.0.1 with a
# generated slurm.conf (free ports, every state, spool, log and pid file in a temporary
# directory), waits for the node to be idle, submits a 2 methods x 2 seeds job array of tiny
# runs (pendulum SAC, hover CCGE) with `sweep.py slurm`, sends one running task the early
# time-limit signal (SIGTERM to its batch shell, as --signal=B:TERM does) so that it
# checkpoints, requeues itself and resumes, waits for every task (scontrol show job), runs
# `sweep.py gather` and checks each run's summary.json and the table. The daemons are stopped
# on exit, whatever the outcome: by their pid files, waiting until they are gone. Nothing that
# is already running on the machine (a system munge or Slurm) is used or touched.
# Needs munge, slurmctld, slurmd and slurm-client (bash scripts/setup.sh --tests).
# KEEP=1 keeps the temporary directory (its path is printed) for a look at the logs.
set -euo pipefail

if [ $# -ne 1 ] || [ ! -x "$1" ]; then
  echo "usage: bash scripts/test_sweep_slurm.sh PATH/TO/ccge" >&2
  exit 2
fi
ccge=$(realpath "$1")
here=$(cd "$(dirname "$0")" && pwd)
python=/usr/bin/python3
for tool in /usr/sbin/munged /usr/sbin/slurmctld /usr/sbin/slurmd /usr/bin/sbatch \
            /usr/bin/scontrol /usr/bin/scancel /usr/bin/sinfo; do
  if [ ! -x "$tool" ]; then
    echo "sweep slurm: FAIL: $tool is missing (bash scripts/setup.sh --tests installs it)" >&2
    exit 1
  fi
done

tmp=$(mktemp -d /tmp/ccge-slurm-test.XXXXXX)
unfinished='RUNNING|PENDING|CONFIGURING|COMPLETING|REQUEUED|SUSPENDED'  # job states to wait on
export SLURM_CONF=$tmp/slurm.conf
job=""

# The pid in a pid file, if the file holds one.
pid_of() { [ -s "$1" ] && cat "$1" || true; }

# Waits up to $2 seconds for process $1 to exit; then SIGKILL.
wait_gone() {
  local pid=$1 i
  for i in $(seq $(($2 * 10))); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  echo "sweep slurm: pid $pid did not stop: SIGKILL" >&2
  kill -KILL "$pid" 2>/dev/null || true
}

# Processes of this test's jobs left behind by a failure: a slurmstepd of this test's slurmd
# or a job's process, each with this test's slurm.conf in its environment.
job_processes() {
  local dir pid env
  for dir in /proc/[0-9]*; do
    pid=${dir#/proc/}
    env=$({ tr '\0' '\n' <"$dir/environ"; } 2>/dev/null) || continue
    grep -qx "SLURM_CONF=$SLURM_CONF" <<<"$env" || continue
    if grep -q '^SLURM_JOB_ID=' <<<"$env" ||
       [ "$(cat "$dir/comm" 2>/dev/null)" = slurmstepd ]; then
      echo "$pid"
    fi
  done
  return 0
}

cleanup() {
  local rc=$? pid
  trap - EXIT INT TERM
  set +e
  if [ -n "$job" ] && [ -s "$tmp/slurmctld.pid" ]; then
    scancel "$job" 2>/dev/null
    for _ in $(seq 100); do
      scontrol -o show job "$job" 2>/dev/null | grep -qE "JobState=($unfinished)" || break
      sleep 0.1
    done
  fi
  for f in slurmd.pid slurmctld.pid munge/munged.pid; do
    pid=$(pid_of "$tmp/$f")
    # The daemon of that pid file (not another process that got its pid since).
    if [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$(basename "${f%.pid}")" ]; then
      kill -TERM "$pid" 2>/dev/null
      wait_gone "$pid" 20
    fi
  done
  for pid in $(job_processes); do  # a job step left behind by a failure
    kill -KILL "$pid" 2>/dev/null
  done
  if [ $rc -ne 0 ]; then
    for log in slurmctld.log slurmd.log munge/munged.log; do
      echo "--- last lines of $log" >&2
      tail -n 15 "$tmp/$log" >&2 2>/dev/null
    done
  fi
  if [ "${KEEP:-0}" = 1 ]; then echo "sweep slurm: kept $tmp"; else rm -rf "$tmp"; fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() {
  echo "sweep slurm: FAIL: $*" >&2
  exit 1
}

# --- munge: its own key, socket, pid, log and seed files.
mkdir -m 711 "$tmp/munge"  # clients need to reach the socket in it
mkdir "$tmp/state" "$tmp/spool"
head -c 1024 /dev/urandom >"$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
/usr/sbin/munged --force --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" \
  --seed-file="$tmp/munge/munged.seed"

# --- slurm.conf: this node on 127.0.0.1, two free ports, every file in $tmp.
read -r ctld_port slurmd_port < <("$python" -c '
import socket
socks = [socket.socket() for _ in range(2)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(*[s.getsockname()[1] for s in socks])')
node=$(hostname -s)
cpus=$(nproc)
memory_mb=$(($(awk '/^MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2))
user=$(id -un)
: >"$tmp/plugstack.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=ccge-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
# cred_expire: a requeued job waits this long before it may start again (default 120 s).
AuthInfo=socket=$tmp/munge/munge.socket,cred_expire=5
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
PlugStackConfig=$tmp/plugstack.conf
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=2
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
/usr/sbin/slurmctld -f "$SLURM_CONF"
/usr/sbin/slurmd -f "$SLURM_CONF" -N "$node"

for _ in $(seq 300); do
  state=$(sinfo -h -n "$node" -o %t 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.1
done
[ "$state" = idle ] || fail "node $node is '${state:-unknown}', not idle, after 30 s"
echo "sweep slurm: node $node idle (slurmctld port $ctld_port, slurmd port $slurmd_port)"

# --- the sweep: 2 methods x 2 seeds; hover long enough to be signalled while it runs.
out=$tmp/sweep
cat >"$tmp/manifest.json" <<EOF
{"ccge": "$ccge", "steps": 400, "eval_every": 200, "eval_episodes": 2, "checkpoint_every": 200,
 "seeds": 2,
 "methods": {"sac-pendulum": ["--task", "pendulum", "--algo", "sac"],
             "ccge-hover": ["--task", "hover", "--algo", "ccge", "--hidden", "64",
                            "--batch", "64", "--steps", "8000"]},
 "slurm": {"cpus": 1, "mem": "500M", "time": "10", "signal_seconds": 120},
 "report": {"metric": "mean_return"}}
EOF
submitted=$("$python" "$here/sweep.py" slurm "$tmp/manifest.json" "$out")
echo "$submitted"
job=$(sed -n 's/^slurm: submitted job \([0-9]*\)$/\1/p' <<<"$submitted")
[ -n "$job" ] || fail "no job id in the output of sweep.py slurm"
grep -q -- "--array=0-3" "$out/slurm/sweep.sbatch" || fail "the batch script has no --array=0-3"
[ "$(wc -l <"$out/slurm/runs.txt")" = 4 ] || fail "runs.txt has not 4 lines"

# Task 2 is ccge-hover-1: once it has evaluated once, the early time-limit signal.
hover_eval=$out/ccge-hover-1/eval.csv
for _ in $(seq 1200); do
  [ -f "$hover_eval" ] && [ "$(wc -l <"$hover_eval")" -ge 2 ] && break
  sleep 0.05
done
[ -f "$hover_eval" ] || fail "task 2 (ccge-hover-1) did not start within 60 s"
scancel --batch --signal=TERM "${job}_2" || fail "scancel --batch --signal=TERM ${job}_2"
echo "sweep slurm: sent SIGTERM to the batch shell of task ${job}_2"

# Every task to its end (a requeued one comes back after cred_expire and the next pass).
for _ in $(seq 1800); do
  states=$(scontrol -o show job "$job" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr -s ' ')
  grep -qE "$unfinished" <<<"$states" || break
  sleep 0.1
done
echo "sweep slurm: job $job:$states"
[ "$(scontrol -o show job "$job" | grep -c 'JobState=COMPLETED')" = 4 ] ||
  fail "not every task COMPLETED: $(scontrol -o show job "$job" |
    grep -o 'ArrayTaskId=[0-9]*\|JobState=[A-Z_]*' | tr '\n' ' ')"
scontrol -o show job "${job}_2" | grep -q 'Restarts=1' || fail "task 2 was not requeued once"
grep -q "sweep.py: requeueing ${job}_2" "$out/slurm/task-2.out" ||
  fail "task 2's log has no requeue: $(cat "$out/slurm/task-2.out")"

# Every run: finished at its total, the signalled one in two sessions (resumed).
for run in sac-pendulum-1:400 sac-pendulum-2:400 ccge-hover-1:8000 ccge-hover-2:8000; do
  dir=$out/${run%%:*}
  "$python" - "$dir/summary.json" "${run##*:}" <<'EOF' || fail "$dir: $(tail -n 3 "$dir/log.txt")"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["finished"] and not s["interrupted"] and s["steps_done"] == int(sys.argv[2]), s
EOF
done
"$python" -c "import json, sys; s = json.load(open(sys.argv[1])); \
  assert s['sessions'] == 2 and s['resumed_from_step'] > 0, s" "$out/ccge-hover-1/summary.json" ||
  fail "ccge-hover-1 was not resumed"
grep -q "== sweep.py resume at" "$out/ccge-hover-1/log.txt" || fail "ccge-hover-1 has no resume"

gathered=$("$python" "$here/sweep.py" gather "$tmp/manifest.json" "$out") ||
  fail "sweep.py gather exited non-zero: $gathered"
echo "$gathered"
# The pendulum runs end at 400 steps: at 8000 they are listed as not included.
for line in "gather: 4 of 4 runs finished" "| ccge-hover | hover | 2 | " \
            "| sac-pendulum | pendulum | 2 / 0 | " "IQM at 400 [95% CI]" "IQM at 8k [95% CI]" \
            "sac-pendulum-2 at 8k: no evaluation at step 8000 (its last is 400)"; do
  grep -qF -- "$line" <<<"$gathered" || fail "gather printed no '$line'"
done
[ -s "$out/results.md" ] || fail "no results.md"
echo "sweep slurm: PASS"
