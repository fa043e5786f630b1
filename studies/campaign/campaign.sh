# The steps of a campaign (a preparation, branches from it, an analysis of the branches), shared
# by the local runner (studies/campaign/local.sh) and the Slurm jobs (studies/campaign/job.sh).
# Sourced, not run. A campaign description is a bash file that sets:
#
#   CAMPAIGN_RUNS       folder of the logs (relative to the repository root)
#   CAMPAIGN_PREPARE    array: the sim arguments of the preparation (e.g. --preset sweep
#                       --prepare-only); its log is $CAMPAIGN_RUNS/prepared.mcap
#   CAMPAIGN_BRANCHES   array: one entry per branch, "NAME KEY=VALUE [KEY=VALUE ...]": the branch
#                       NAME starts from the prepared state with these `--set` changes; its log
#                       is $CAMPAIGN_RUNS/NAME.mcap (and NAME.part1.mcap ... after interruptions)
#   campaign_analysis   a function run by the analysis step (after every branch has finished)
#
# and may set CAMPAIGN_OUT (where the analysis writes; default results/<name of the description's
# folder>). Every step is idempotent: a step whose `NAME.done` marker exists is never run again; a
# step whose log exists without the marker was interrupted (a signal, a time limit, a crash, a
# requeue) and is continued with `sim resume` from the newest of its logs that holds a checkpoint,
# into the next part log, bit for bit where an uninterrupted run ends.
#
# Environment: SIM (the sim binary, default target/release/sim), ANALYZE (default
# target/debug/analyze, where the tests build it), THREADS (threads per sim run; default
# SLURM_CPUS_PER_TASK inside a Slurm job, else all cores), NICE (default 0).

# Loads a description; fails naming what is missing.
campaign_load() {
  local desc=$1
  if [ ! -f "$desc" ]; then
    echo "campaign: no description file $desc" >&2
    return 2
  fi
  CAMPAIGN_DESC=$desc
  unset CAMPAIGN_RUNS CAMPAIGN_OUT
  CAMPAIGN_PREPARE=()
  CAMPAIGN_BRANCHES=()
  unset -f campaign_analysis
  # shellcheck disable=SC1090
  source "$desc"
  local missing=()
  [ -n "${CAMPAIGN_RUNS:-}" ] || missing+=(CAMPAIGN_RUNS)
  [ "${#CAMPAIGN_PREPARE[@]}" -gt 0 ] || missing+=(CAMPAIGN_PREPARE)
  [ "${#CAMPAIGN_BRANCHES[@]}" -gt 0 ] || missing+=(CAMPAIGN_BRANCHES)
  declare -F campaign_analysis > /dev/null || missing+=("the function campaign_analysis")
  if [ "${#missing[@]}" -gt 0 ]; then
    echo "campaign: $desc does not define ${missing[*]}" >&2
    return 2
  fi
  CAMPAIGN_OUT=${CAMPAIGN_OUT:-results/$(basename "$(dirname "$desc")")}
  SIM=${SIM:-target/release/sim}
  ANALYZE=${ANALYZE:-target/debug/analyze}
  if [ -n "${THREADS:-}" ]; then THREADS_SET_BY_USER=1; fi
  THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-$(nproc)}}
  NICE=${NICE:-0}
  mkdir -p "$CAMPAIGN_RUNS"
}

# A timestamped line, also appended to $CAMPAIGN_RUNS/timings.log.
campaign_log() {
  echo "[$(date -u +%Y-%m-%dT%H:%M:%S)] $*" | tee -a "$CAMPAIGN_RUNS/timings.log" >&2
}

# The names of the branches, in order.
campaign_branch_names() {
  local b
  for b in "${CAMPAIGN_BRANCHES[@]}"; do echo "${b%% *}"; done
}

# The entry of branch NAME ("NAME KEY=VALUE ...").
campaign_branch_entry() {
  local b
  for b in "${CAMPAIGN_BRANCHES[@]}"; do
    if [ "${b%% *}" = "$1" ]; then
      echo "$b"
      return 0
    fi
  done
  echo "campaign: no branch $1 in $CAMPAIGN_DESC (branches: $(campaign_branch_names | tr '\n' ' '))" >&2
  return 2
}

# The logs of step NAME in order: NAME.mcap, NAME.part1.mcap, NAME.part2.mcap, ...
campaign_logs() {
  ls "$CAMPAIGN_RUNS/$1".mcap "$CAMPAIGN_RUNS/$1".part*.mcap 2> /dev/null | sort -V || true
}

# The newest log of step NAME that holds a checkpoint (a part cut off before its first one does
# not); empty if none.
campaign_newest_with_checkpoint() {
  local l newest=""
  for l in $(campaign_logs "$1"); do
    if "$SIM" digest "$l" > /dev/null 2>&1; then newest=$l; fi
  done
  echo "$newest"
}

# Whether step NAME has finished.
campaign_done() {
  [ -e "$CAMPAIGN_RUNS/$1.done" ]
}

# Runs step NAME: sim with the given arguments into NAME.mcap, or, where NAME was interrupted,
# `sim resume` of its newest log with a checkpoint into the next part. Returns sim's status: 0
# finished (the marker is written), 130 stopped by a signal (resumable), anything else failed.
# A sim run in the background, so that a batch job's signal handler can forward a signal to it
# ($CAMPAIGN_SIM_PID).
campaign_step() {
  local name=$1 base="$CAMPAIGN_RUNS/$1" t0 from parts k rc
  shift
  if campaign_done "$name"; then
    campaign_log "$name: finished before; not run again"
    return 0
  fi
  t0=$(date +%s)
  parts=$(campaign_logs "$name")
  if [ -n "$parts" ]; then
    from=$(campaign_newest_with_checkpoint "$name")
    if [ -z "$from" ]; then
      # Killed before its first checkpoint: nothing to continue, start again.
      campaign_log "$name: $(echo "$parts" | wc -w) log(s) without a checkpoint; starting again"
      # shellcheck disable=SC2086
      rm -f $parts
      campaign_step "$name" "$@"
      return $?
    fi
    k=$(echo "$parts" | sed -n 's/.*\.part\([0-9]*\)\.mcap$/\1/p' | sort -n | tail -1)
    k=$(( ${k:-0} + 1 ))
    campaign_log "$name: resume $from -> $base.part$k.mcap ($THREADS threads)"
    nice -n "$NICE" "$SIM" resume "$from" --out "$base.part$k.mcap" --threads "$THREADS" --quiet &
  else
    campaign_log "$name: sim $* ($THREADS threads, $("$SIM" --version))"
    nice -n "$NICE" "$SIM" "$@" --out "$base.mcap" --threads "$THREADS" --quiet &
  fi
  CAMPAIGN_SIM_PID=$!
  # A batch job's signal that came before sim was started (CAMPAIGN_SIGNALLED, set by the job's
  # handler) is passed on now.
  if [ "${CAMPAIGN_SIGNALLED:-0}" = 1 ]; then kill -TERM "$CAMPAIGN_SIM_PID" 2> /dev/null || true; fi
  # A signal handled by the caller interrupts `wait`; wait again until sim has exited.
  rc=0
  while :; do
    wait "$CAMPAIGN_SIM_PID" && rc=0 || rc=$?
    kill -0 "$CAMPAIGN_SIM_PID" 2> /dev/null || break
  done
  CAMPAIGN_SIM_PID=
  case $rc in
    0)
      touch "$base.done"
      campaign_log "$name: done in $(( $(date +%s) - t0 )) s"
      ;;
    130) campaign_log "$name: stopped by a signal after $(( $(date +%s) - t0 )) s (checkpoint written; resumable)" ;;
    *) campaign_log "$name: sim failed with status $rc after $(( $(date +%s) - t0 )) s" ;;
  esac
  return "$rc"
}

# The preparation step.
campaign_prepare() {
  campaign_step prepared "${CAMPAIGN_PREPARE[@]}"
}

# Branch NAME: from the newest prepared log, with the branch's `--set` changes.
campaign_branch() {
  local entry name sets=() kv from
  entry=$(campaign_branch_entry "$1") || return 2
  name=${entry%% *}
  for kv in ${entry#"$name"}; do sets+=(--set "$kv"); done
  if ! campaign_done prepared; then
    echo "campaign: branch $name needs the preparation, which has not finished ($CAMPAIGN_RUNS/prepared.done is missing)" >&2
    return 2
  fi
  from=$(campaign_newest_with_checkpoint prepared)
  campaign_step "$name" --from "$from" "${sets[@]}"
}

# The analysis step: every branch must have finished.
campaign_analyse() {
  local n missing=()
  for n in $(campaign_branch_names); do campaign_done "$n" || missing+=("$n"); done
  if [ "${#missing[@]}" -gt 0 ]; then
    echo "campaign: cannot analyse, branches not finished: ${missing[*]}" >&2
    return 2
  fi
  mkdir -p "$CAMPAIGN_OUT"
  local t0
  t0=$(date +%s)
  campaign_log "analysis -> $CAMPAIGN_OUT"
  campaign_analysis
  campaign_log "analysis done in $(( $(date +%s) - t0 )) s -> $CAMPAIGN_OUT"
  cp "$CAMPAIGN_RUNS/timings.log" "$CAMPAIGN_OUT/timings.log"
}

# The local runner: the preparation, then up to JOBS branches at once (default 1; THREADS each,
# default all cores / JOBS), then the analysis. SKIP_SIM=1: the analysis only (of what has
# finished); SKIP_ANALYSIS=1: no analysis. A branch whose log another process has open is left
# to that process (another runner on the same folder). A failed step stops the runner (branches
# already running finish on their own); run it again to continue.
campaign_run_local() {
  local jobs=${JOBS:-1} running=0 name
  if [ -z "${THREADS_SET_BY_USER:-}" ] && [ -z "${SLURM_CPUS_PER_TASK:-}" ]; then
    THREADS=$(( $(nproc) / jobs > 0 ? $(nproc) / jobs : 1 ))
  fi
  if [ -z "${SKIP_SIM:-}" ]; then
    campaign_prepare || return $?
    for name in $(campaign_branch_names); do
      campaign_done "$name" && continue
      if command -v fuser > /dev/null && fuser -s $(campaign_logs "$name") 2> /dev/null; then
        campaign_log "$name: its log is open in another process; left to it"
        continue
      fi
      if [ "$running" -ge "$jobs" ]; then
        wait -n || return $?
        running=$((running - 1))
      fi
      campaign_branch "$name" &
      running=$((running + 1))
    done
    while [ "$running" -gt 0 ]; do
      wait -n || return $?
      running=$((running - 1))
    done
  fi
  [ -n "${SKIP_ANALYSIS:-}" ] || campaign_analyse
}
