#!/usr/bin/env bash
# The campaign on a real Slurm (issue 35): a single-node cluster on localhost, in a temporary
# state directory, runs the tiny campaign of tests/slurm/campaign.sh (a preparation, three
# branches, an analysis) as studies/campaign/slurm.sh submits it. While it runs, this script
# requeues one running branch by hand (`scontrol requeue`) and cuts the time limit of another to
# one minute, so that Slurm sends it the time-limit signal (`--signal=B:TERM@55`); both must stop
# with a checkpoint, requeue and continue with `sim resume`. Then every branch's final state must
# be bit-identical (`sim digest`) to the same campaign run by the local runner, the short branch
# must have run once, the analysis job must have run, and a second submission must submit no
# branch. Everything it started (the two daemons by PID, the jobs, their processes) is stopped
# and its directory removed on exit. About 2-3 minutes; the install of Slurm, where needed,
# about 30 s.
#
# Slurm: Debian's slurmctld, slurmd and slurm-client (22.05), installed with apt-get where missing.
# The daemons run as plain background processes (no systemd), with auth/none, no accounting.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
deadline=$(( $(date +%s) + 900 ))
fail() { echo "tests/slurm/check.sh: FAIL: $*" >&2; exit 1; }

if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v sbatch > /dev/null; then
  echo "== Slurm is missing: installing slurmctld, slurmd and slurm-client from Debian"
  if [ "$(id -u)" = 0 ]; then sudo=""; elif sudo -n true 2> /dev/null; then sudo="sudo -n"; else
    fail "Slurm is not installed and apt-get needs root (no root, no passwordless sudo)"
  fi
  command -v apt-get > /dev/null || fail "Slurm is not installed and there is no apt-get to install it"
  log=$(mktemp)
  if ! { timeout 300 $sudo apt-get update -qq &&
    DEBIAN_FRONTEND=noninteractive timeout 300 $sudo apt-get install -y -qq --no-install-recommends \
      slurmctld slurmd slurm-client; } > "$log" 2>&1; then
    tail -20 "$log"
    fail "could not install Slurm with apt-get (output above)"
  fi
  rm -f "$log"
fi

target=${CARGO_TARGET_DIR:-target}
cargo build --locked --bin sim --bin analyze
export SIM=$root/$target/debug/sim ANALYZE=$root/$target/debug/analyze
case $target in /*) export SIM=$target/debug/sim ANALYZE=$target/debug/analyze ;; esac

work=$(mktemp -d /tmp/shearcell-slurm.XXXXXX)
daemons=()
cleanup() {
  local rc=$?
  set +e
  if [ -n "${SLURM_CONF:-}" ] && [ "${#daemons[@]}" -gt 0 ]; then
    # Jobs first: `scontrol shutdown` would leave running job steps behind.
    scancel --quiet --full $(squeue -h -o %A 2> /dev/null | sort -u) 2> /dev/null
    for _ in $(seq 1 40); do
      [ -z "$(squeue -h -t RUNNING,COMPLETING 2> /dev/null)" ] && break
      sleep 0.5
    done
    kill "${daemons[@]}" 2> /dev/null
    for _ in $(seq 1 20); do
      kill -0 "${daemons[@]}" 2> /dev/null || break
      sleep 0.5
    done
    kill -9 "${daemons[@]}" 2> /dev/null
  fi
  # Whatever the jobs left (their sim runs write under $work).
  pkill -f -- "$work" 2> /dev/null
  sleep 0.5
  pkill -9 -f -- "$work" 2> /dev/null
  if [ "$rc" != 0 ] && [ -d "$work" ]; then
    echo "== on failure: the campaign's timings and the daemons' logs"
    tail -n 40 "$work"/slurm-runs/timings.log "$work"/log/*.log 2> /dev/null
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Two free TCP ports for the daemons.
read -r port1 port2 < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
mkdir -p "$work/state" "$work/spool" "$work/log"
export SLURM_CONF=$work/slurm.conf
cpus=$(nproc)
cat > "$SLURM_CONF" <<EOF
ClusterName=shearcelltest
SlurmctldHost=localhost
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
SlurmctldPort=$port1
SlurmdPort=$port2
AuthType=auth/none
CredType=cred/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ReturnToService=2
MinJobAge=900
KillWait=30
# A requeued job starts again once its old credential has expired (default 120 s; starting it
# earlier with scontrol update StartTime=now gets it killed: "Job credential revoked").
AuthInfo=cred_expire=5
NodeName=localhost CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" > "$work/log/slurmctld.out" 2>&1 &
daemons+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" > "$work/log/slurmd.out" 2>&1 &
daemons+=($!)
for _ in $(seq 1 60); do
  [ "$(sinfo -h -o %T 2> /dev/null)" = idle ] && break
  kill -0 "${daemons[@]}" 2> /dev/null || break
  sleep 0.5
done
if [ "$(sinfo -h -o %T 2> /dev/null)" != idle ]; then
  tail -n 20 "$work"/log/*.out "$work"/log/*.log 2> /dev/null
  fail "the single-node Slurm cluster did not come up within 30 s (logs above)"
fi
echo "== Slurm $(sinfo -V) up on localhost:$port1 ($cpus CPUs), state in $work"

# The reference: the same campaign, run by the local runner (two branches at a time).
lengths=(--var LONG_S=6 --var MID_S=3)
RUNS=$work/local-runs LONG_S=6 MID_S=3 JOBS=2 THREADS=1 SKIP_ANALYSIS=1 \
  studies/campaign/local.sh tests/slurm/campaign.sh 2> "$work/local.err" &
local_pid=$!

studies/campaign/slurm.sh tests/slurm/campaign.sh --no-build --cpus-per-task 1 --time 5 \
  --signal-lead 55 --var RUNS="$work/slurm-runs" "${lengths[@]}" | tee "$work/submitted.txt"
array=$(sed -n 's/^branches: array job \([0-9]*\).*/\1/p' "$work/submitted.txt")
analysis=$(sed -n 's/^analysis: job \([0-9]*\).*/\1/p' "$work/submitted.txt")
[ -n "$array" ] && [ -n "$analysis" ] || fail "slurm.sh did not submit a branch array and an analysis job"
runs=$work/slurm-runs
state() { scontrol show job "$1" 2> /dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }
# The branches: 0 = mu-0.5 (6 s of shearing: its time limit is cut), 1 = mu-0.1 (3 s: requeued by
# hand), 2 = mu-0 (0.5 s: runs once).
requeued=0 limited=0 restored=0
while :; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "the campaign did not finish within the test's 15 minutes"
  s0=$(state "${array}_0") s1=$(state "${array}_1")
  if [ "$requeued" = 0 ] && [ "$s1" = RUNNING ] && [ -n "$(SIM=$SIM bash -c "source studies/campaign/campaign.sh; CAMPAIGN_RUNS=$runs; campaign_newest_with_checkpoint mu-0.1")" ]; then
    scontrol requeue "${array}_1"
    echo "== $(date +%T) requeued the running branch ${array}_1 (mu-0.1) by hand"
    requeued=1
  fi
  if [ "$limited" = 0 ] && [ "$s0" = RUNNING ]; then
    scontrol update JobId="${array}_0" TimeLimit=1
    echo "== $(date +%T) cut the time limit of the running branch ${array}_0 (mu-0.5) to 1 min (signal 55 s before it)"
    limited=1
  fi
  # Once it has been signalled and has requeued itself, the branch gets its 5 minutes back (with
  # one minute left at a start it would be signalled again at once, before it can progress).
  if [ "$limited" = 1 ] && [ "$restored" = 0 ] && grep -q "job ${array}_0: requeued" "$runs/timings.log"; then
    scontrol update JobId="${array}_0" TimeLimit=5
    echo "== $(date +%T) ${array}_0 requeued itself after the time-limit signal; its time limit is 5 min again"
    restored=1
  fi
  a=$(state "$analysis")
  case $a in
    COMPLETED) break ;;
    FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | DEADLINE) fail "the analysis job ended $a" ;;
  esac
  if [ "$a" = PENDING ] && scontrol show job "$analysis" | grep -q "Reason=DependencyNeverSatisfied"; then
    fail "a branch failed: the analysis job can never run"
  fi
  sleep 1
done
echo "== $(date +%T) the analysis job $analysis completed"
wait "$local_pid" || { cat "$work/local.err"; fail "the local runner failed"; }

# Every branch ends bit for bit where the local run ends.
for n in mu-0.5 mu-0.1 mu-0; do
  [ -e "$runs/$n.done" ] || fail "$n has no .done marker"
  slurm_end=$(bash -c "source studies/campaign/campaign.sh; SIM=$SIM; CAMPAIGN_RUNS=$runs; campaign_newest_with_checkpoint $n")
  d_slurm=$("$SIM" digest "$slurm_end")
  d_local=$("$SIM" digest "$work/local-runs/$n.mcap")
  echo "   $n: slurm  $d_slurm"
  echo "   $n: local  $d_local"
  [ "${d_slurm%% *}" = "${d_local%% *}" ] || fail "$n did not end bit-identical to the local run"
done
grep -q "job ${array}_0 (branch): SIGTERM received" "$runs/timings.log" || fail "mu-0.5 never received the time-limit signal"
grep -q "job ${array}_0: requeued" "$runs/timings.log" || fail "mu-0.5 did not requeue itself after the signal"
grep -q "mu-0.5: resume" "$runs/timings.log" || fail "mu-0.5 was not resumed"
grep -q "mu-0.1: resume" "$runs/timings.log" || fail "mu-0.1 was not resumed after its requeue"
ls "$runs"/mu-0.5.part*.mcap "$runs"/mu-0.1.part*.mcap > /dev/null || fail "no part logs of the interrupted branches"
[ "$(grep -c "mu-0: sim " "$runs/timings.log")" = 1 ] || fail "mu-0 ran more than once"
! ls "$runs"/mu-0.part*.mcap > /dev/null 2>&1 || fail "mu-0 has part logs"
restarts=$(scontrol show job "${array}_0" | sed -n 's/.*Restarts=\([0-9]*\).*/\1/p')
[ "${restarts:-0}" -ge 1 ] || fail "mu-0.5 shows no restart in Slurm"
[ "$(wc -l < "$runs/analysis/digests.txt")" = 3 ] && [ -s "$runs/analysis/sweep.csv" ] ||
  fail "the analysis job did not write digests.txt and sweep.csv"
# A second submission: every step has finished, so only an analysis job is submitted.
again=$(studies/campaign/slurm.sh tests/slurm/campaign.sh --no-build --cpus-per-task 1 --var RUNS="$runs" "${lengths[@]}")
echo "$again" | grep -q "^preparation: finished before" && echo "$again" | grep -q "^branches: all finished before" ||
  fail "a second submission did not skip the finished steps: $again"
echo "== the time-limited branch restarted $restarts time(s); every branch bit-identical to the local run"
grep -E "SIGTERM|requeue|resume|done in" "$runs/timings.log" | sed 's/^/   /'
echo "tests/slurm/check.sh: ok"
