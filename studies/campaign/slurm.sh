#!/usr/bin/env bash
# Submits a campaign to Slurm in one command: a preparation job, an array of branch jobs (one per
# branch of the description) that start when the preparation has succeeded (afterok), and an
# analysis job that starts when every branch has succeeded. Each job asks for SIGTERM LEAD
# seconds before its time limit; on it the run writes a checkpoint and stops, and the job
# requeues itself and continues its log with `sim resume` (studies/campaign/job.sh). Submitting
# again continues a campaign: finished steps are skipped (not submitted, and never run twice).
#
# Usage (from anywhere in the repository):
#   studies/campaign/slurm.sh DESCRIPTION [options]
#   studies/campaign/slurm.sh studies/friction-sweep/campaign.sh --partition cpu --account proj \
#       --time 06:00:00 --cpus-per-task 16 --var MUS="0 0.01 0.1 1.0" --var SHEAR_S=50
#
# Options:
#   --partition P        partition of every job (default: the cluster's default)
#   --account A          account to charge (default: the user's default)
#   --time T             time limit of each branch job, as Slurm takes it (default 02:00:00);
#                        a branch longer than this runs in several jobs, resumed bit for bit
#   --prepare-time T     time limit of the preparation job (default: --time)
#   --analysis-time T    time limit of the analysis job (default 01:00:00)
#   --cpus-per-task N    CPUs (and sim threads) per job (default 2); results do not depend on it
#   --mem M              memory per job, as Slurm takes it (default: the cluster's default)
#   --signal-lead S      seconds before the time limit at which the jobs are signalled (default
#                        300; Slurm may signal up to a minute earlier than asked)
#   --var KEY=VALUE      a variable of the description (e.g. MUS, SHEAR_S, RATE_HZ), exported
#                        to every job (repeatable)
#   --mus "M ..."        the friction sweep's mu_p values (the same as --var MUS="M ...")
#   --only "NAME ..."    submit only these branches (by name)
#   --sbatch-arg ARG     one more sbatch argument for every job (repeatable), e.g. --qos=long
#   --no-build           do not build sim and analyze first (they must exist: SIM, ANALYZE)
#   --dry-run            print the sbatch commands instead of running them
# Environment: SIM, ANALYZE, NICE as studies/campaign/campaign.sh says.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage >&2; exit 2; }
case $1 in -h | --help) usage; exit 0 ;; esac
desc=$1
shift
partition="" account="" time_limit=02:00:00 prepare_time="" analysis_time=01:00:00 cpus=2 mem=""
lead=300 only="" build=1 dry=0 extra=()
while [ $# -gt 0 ]; do
  opt=$1
  need() { [ $# -ge 2 ] || { echo "slurm.sh: $opt needs a value" >&2; exit 2; }; }
  case $opt in
    --partition) need "$@"; partition=$2; shift ;;
    --account) need "$@"; account=$2; shift ;;
    --time) need "$@"; time_limit=$2; shift ;;
    --prepare-time) need "$@"; prepare_time=$2; shift ;;
    --analysis-time) need "$@"; analysis_time=$2; shift ;;
    --cpus-per-task) need "$@"; cpus=$2; shift ;;
    --mem) need "$@"; mem=$2; shift ;;
    --signal-lead) need "$@"; lead=$2; shift ;;
    --var)
      need "$@"
      case $2 in
        [A-Za-z_]*=*) export "${2?}" ;;
        *) echo "slurm.sh: --var $2: expected KEY=VALUE" >&2; exit 2 ;;
      esac
      shift
      ;;
    --mus) need "$@"; export MUS=$2; shift ;;
    --only) need "$@"; only=$2; shift ;;
    --sbatch-arg) need "$@"; extra+=("$2"); shift ;;
    --no-build) build=0 ;;
    --dry-run) dry=1 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "slurm.sh: unknown option $opt (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case $cpus in '' | *[!0-9]* | 0) echo "slurm.sh: --cpus-per-task $cpus must be a positive integer" >&2; exit 2 ;; esac
case $lead in '' | *[!0-9]*) echo "slurm.sh: --signal-lead $lead must be whole seconds" >&2; exit 2 ;; esac
prepare_time=${prepare_time:-$time_limit}
# Slurm's time formats (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS) in seconds.
seconds() {
  local t=$1 d=0 h=0 m=0 s=0
  case $t in *-*) d=${t%%-*}; t=${t#*-} ;; esac
  IFS=: read -r -a f <<< "$t"
  if [ "$d" != 0 ] || [[ $1 == *-* ]]; then
    h=${f[0]:-0} m=${f[1]:-0} s=${f[2]:-0}
  else
    case ${#f[@]} in 1) m=${f[0]} ;; 2) m=${f[0]} s=${f[1]} ;; *) h=${f[0]} m=${f[1]} s=${f[2]} ;; esac
  fi
  for x in "$d" "$h" "$m" "$s"; do [[ $x =~ ^[0-9]+$ ]] || return 1; done
  echo $(( ((10#$d * 24 + 10#$h) * 60 + 10#$m) * 60 + 10#$s ))
}
for opt_time in "--time $time_limit" "--prepare-time $prepare_time"; do
  t=$(seconds "${opt_time#* }") || { echo "slurm.sh: ${opt_time%% *} ${opt_time#* }: not a Slurm time (minutes, HH:MM:SS, D-HH:MM:SS)" >&2; exit 2; }
  # A job that starts with less than the lead left is signalled at once and cannot progress.
  if [ "$t" -lt $(( 2 * lead )) ]; then
    echo "slurm.sh: ${opt_time%% *} ${opt_time#* } ($t s) must be at least twice --signal-lead ($lead s)" >&2
    exit 2
  fi
done
cd "$root"
case $desc in /*) ;; *) [ -f "$desc" ] || desc=$OLDPWD/$desc ;; esac
desc=$(realpath --relative-to="$root" "$desc")
if [ "$dry" = 0 ] && ! command -v sbatch > /dev/null; then
  echo "slurm.sh: sbatch not found: this machine is not a Slurm submit host (run studies/campaign/local.sh instead)" >&2
  exit 2
fi
if [ "$build" = 1 ] && [ "$dry" = 0 ]; then
  [ -n "${SIM:-}" ] || cargo build --release --locked --bin sim
  [ -n "${ANALYZE:-}" ] || cargo build --locked --bin analyze
fi
# The jobs see what this script sees: the binaries, the variables.
export SIM=${SIM:-target/release/sim} ANALYZE=${ANALYZE:-target/debug/analyze}
export NICE=${NICE:-0}
# shellcheck source=studies/campaign/campaign.sh
source studies/campaign/campaign.sh
campaign_load "$desc"
unset THREADS
for b in "$SIM" "$ANALYZE"; do
  [ -x "$b" ] || [ "$dry" = 1 ] || { echo "slurm.sh: $b is missing (build it, or set SIM / ANALYZE)" >&2; exit 2; }
done

mkdir -p "$CAMPAIGN_RUNS/slurm"
common=(--parsable --chdir "$root" --cpus-per-task "$cpus" --requeue --open-mode=append
  --signal "B:TERM@$lead" --export ALL)
[ -z "$partition" ] || common+=(--partition "$partition")
[ -z "$account" ] || common+=(--account "$account")
[ -z "$mem" ] || common+=(--mem "$mem")
common+=("${extra[@]}")
name=$(basename "$(dirname "$desc")")
submit() {
  if [ "$dry" = 1 ]; then
    printf 'sbatch' >&2
    printf ' %q' "$@" >&2
    echo >&2
    echo "DRYRUN"
  else
    sbatch "$@"
  fi
}

# The branches to run: all (or --only), less those finished.
indices=()
k=0
for n in $(campaign_branch_names); do
  if { [ -z "$only" ] || [[ " $only " == *" $n "* ]]; } && ! campaign_done "$n"; then indices+=("$k"); fi
  k=$((k + 1))
done
for n in $only; do campaign_branch_entry "$n" > /dev/null || exit 2; done

dep=()
if campaign_done prepared; then
  echo "preparation: finished before ($CAMPAIGN_RUNS/prepared.done)"
else
  prep=$(submit "${common[@]}" --job-name "$name-prepare" --time "$prepare_time" \
    --output "$CAMPAIGN_RUNS/slurm/%x-%j.out" studies/campaign/job.sh "$desc" prepare)
  echo "preparation: job $prep"
  dep=(--dependency "afterok:${prep%%;*}")
fi
adep=()
if [ "${#indices[@]}" -gt 0 ]; then
  list=$(IFS=,; echo "${indices[*]}")
  array=$(submit "${common[@]}" "${dep[@]}" --job-name "$name-branch" --time "$time_limit" --array "$list" \
    --output "$CAMPAIGN_RUNS/slurm/%x-%A_%a.out" studies/campaign/job.sh "$desc" branch)
  echo "branches: array job $array, tasks $list ($(for i in "${indices[@]}"; do campaign_branch_names | sed -n "$((i + 1))p"; done | tr '\n' ' '))"
  adep=(--dependency "afterok:${array%%;*}")
else
  echo "branches: all finished before"
  adep=("${dep[@]}")
fi
analysis=$(submit "${common[@]}" "${adep[@]}" --job-name "$name-analyse" --time "$analysis_time" \
  --output "$CAMPAIGN_RUNS/slurm/%x-%j.out" studies/campaign/job.sh "$desc" analyse)
echo "analysis: job $analysis -> $CAMPAIGN_OUT"
echo "logs: $CAMPAIGN_RUNS (timings.log, slurm/*.out); watch with: squeue -u \$USER"
if [ "$dry" = 0 ]; then
  echo "[$(date -u +%Y-%m-%dT%H:%M:%S)] submitted $desc: preparation ${prep:-done}, branches ${array:-none} (${indices[*]:-}), analysis $analysis" \
    >> "$CAMPAIGN_RUNS/slurm/submitted.log"
fi
