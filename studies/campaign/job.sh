#!/usr/bin/env bash
# One Slurm job of a campaign: `job.sh DESCRIPTION prepare|branch|analyse`, submitted by
# studies/campaign/slurm.sh (which sets the working directory to the repository root). A branch
# job is a task of the branch array: SLURM_ARRAY_TASK_ID is the index of its branch in the
# description's CAMPAIGN_BRANCHES. Threads follow SLURM_CPUS_PER_TASK.
#
# Time limits: the job is submitted with `--signal=B:TERM@LEAD`, so this script receives SIGTERM
# LEAD seconds before its time limit. It passes the signal on to sim, which finishes its stretch
# of steps, writes a checkpoint and stops (exit 130); then the job requeues itself with
# `scontrol requeue`, and the requeued job continues the log with `sim resume` (a further part
# log, bit for bit). An external `scontrol requeue` or a preemption signals sim directly; the
# same happens. A finished step (its `.done` marker) is never run again.
set -uo pipefail
desc=${1:?usage: job.sh DESCRIPTION prepare|branch|analyse}
step=${2:?usage: job.sh DESCRIPTION prepare|branch|analyse}
# shellcheck source=studies/campaign/campaign.sh
source studies/campaign/campaign.sh
campaign_load "$desc" || exit 2
# The job as squeue shows it: ARRAYJOB_TASK for a branch.
job=${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}
job=${job:-${SLURM_JOB_ID:-?}}
CAMPAIGN_SIGNALLED=0
on_term() {
  CAMPAIGN_SIGNALLED=1
  campaign_log "job $job ($step): SIGTERM received"
  if [ -n "${CAMPAIGN_SIM_PID:-}" ]; then kill -TERM "$CAMPAIGN_SIM_PID" 2> /dev/null || true; fi
}
trap on_term TERM
campaign_log "job $job ($step) starts on $(hostname), restart ${SLURM_RESTART_COUNT:-0}, $THREADS threads"
case $step in
  prepare) campaign_prepare ;;
  branch)
    name=$(campaign_branch_names | sed -n "$(( ${SLURM_ARRAY_TASK_ID:?branch jobs are array tasks} + 1 ))p")
    if [ -z "$name" ]; then
      echo "campaign: array index $SLURM_ARRAY_TASK_ID is past the $(campaign_branch_names | wc -l) branches of $desc" >&2
      exit 2
    fi
    campaign_branch "$name"
    ;;
  analyse) campaign_analyse ;;
  *) echo "job.sh: unknown step $step (prepare, branch or analyse)" >&2; exit 2 ;;
esac
rc=$?
if [ "$rc" = 130 ] || { [ "$CAMPAIGN_SIGNALLED" = 1 ] && [ "$rc" != 0 ]; }; then
  # Stopped by a signal with a checkpoint: run again later from it.
  if scontrol requeue "${SLURM_JOB_ID:?}" 2> /dev/null; then
    campaign_log "job $job: requeued; it continues from the checkpoint"
    exit 0
  fi
  # Refused: the job is already being requeued (`scontrol requeue` by hand, a preemption), and
  # then continues by itself, or this cluster does not allow requeueing.
  campaign_log "job $job: stopped; scontrol requeue refused (already requeued by Slurm or by hand, or not allowed here: then resubmit with studies/campaign/slurm.sh, finished steps are kept)"
  exit 1
fi
exit "$rc"
