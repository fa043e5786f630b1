#!/usr/bin/env bash
# The paper's friction sweep on this machine: the campaign studies/friction-sweep/campaign.sh
# (one preparation of the `sweep` preset at mu_p = 0, nine shearing branches from its checkpoint,
# then `analyze sweep`, `analyze figures` and each branch's tables into results/friction-sweep/),
# run by the local runner. On a cluster the same campaign runs as Slurm jobs:
# studies/campaign/slurm.sh studies/friction-sweep/campaign.sh (docs/cluster.md). Resumable: a
# branch whose log exists without its `.done` marker was interrupted and is continued with
# `sim resume` (a further part log); finished branches are kept.
#
# Usage (from the repository root):
#   studies/friction-sweep/run.sh                 # all nine values, the preset's 8 s of shearing
#   SHEAR_S=4 studies/friction-sweep/run.sh       # shorter branches
#   RATE_HZ=0.01 SHEAR_S=25 JOBS=2 studies/friction-sweep/run.sh   # the paper's f_o, a quarter
#                                                 # turn (results/friction-sweep/)
#   MUS="0 0.5" studies/friction-sweep/run.sh     # a subset
#   EXTEND_S=8 studies/friction-sweep/run.sh      # continue finished branches to 8 s of shearing
#                                                 # (a further part log each; analysis joins them)
# Environment: the description's variables (PRESET, MUS, SHEAR_S, RATE_HZ, RUNS, OUT,
# ANALYZE_ARGS), and the runner's: JOBS (branches run at once, default 1), THREADS (threads per
# branch, default all cores / JOBS), NICE (default 0), SKIP_SIM=1 (analysis only). On 2 cores,
# JOBS=2 gets about as many branches through per hour as one branch on both cores (≈ 5 % more at
# 6e4e275, 2026-12-17; ≈ 20 % more at f9ccce0, before the 2-thread step's waits were cut):
# results/paper-cell.md has the measurements.
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
desc=studies/friction-sweep/campaign.sh
if [ -z "${EXTEND_S:-}" ]; then
  exec studies/campaign/local.sh "$desc"
fi
# EXTEND_S: the branches, then each finished one continued to EXTEND_S s of shearing, then the
# analysis of all parts.
SKIP_ANALYSIS=1 studies/campaign/local.sh "$desc"
cargo build --locked --bin analyze
SIM=${SIM:-target/release/sim}
# shellcheck source=studies/campaign/campaign.sh
source studies/campaign/campaign.sh
campaign_load "$desc"
for name in $(campaign_branch_names); do
  base="$CAMPAIGN_RUNS/$name"
  [ -e "$base.done" ] && [ ! -e "$base.extend-$EXTEND_S.done" ] || continue
  last=$(campaign_newest_with_checkpoint "$name")
  k=$(campaign_logs "$name" | sed -n 's/.*\.part\([0-9]*\)\.mcap$/\1/p' | sort -n | tail -1)
  out="$base.part$(( ${k:-0} + 1 )).mcap"
  t0=$(date +%s)
  campaign_log "$name: extend $last to $EXTEND_S s of shearing -> $out"
  nice -n "$NICE" "$SIM" --from "$last" --set split_bottom.shear_time="$EXTEND_S" --out "$out" --threads "$THREADS" --quiet
  touch "$base.extend-$EXTEND_S.done"
  campaign_log "$name extended in $(( $(date +%s) - t0 )) s"
done
campaign_analyse
