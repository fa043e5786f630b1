# The paper's friction sweep as a campaign (studies/campaign/campaign.sh says the format): one
# preparation of a split-bottom preset at mu_p = 0, one shearing branch per mu_p from its
# checkpoint, then `analyze sweep`, `analyze figures`, each branch's fields, band fits and PDF
# tables, and the findings tables. Run it here with studies/friction-sweep/run.sh (or
# studies/campaign/local.sh), on a cluster with studies/campaign/slurm.sh.
#
# Variables (environment, or `--var KEY=VALUE` of slurm.sh):
#   PRESET     the split-bottom preset (default sweep; `paper` is the paper's own cell)
#   MUS        the mu_p values (default the nine of the paper's sweep)
#   SHEAR_S    seconds of shearing per branch (default 8)
#   RATE_HZ    f_o [1/s] of the branches (default: the preset's; the paper's is 0.01)
#   RUNS       the log folder (default runs/friction-sweep)
#   OUT        where the analysis writes (default results/friction-sweep)
#   ANALYZE_ARGS  extra analyze options (e.g. --from-time, --dr)
#   ANALYSIS_JOBS analysis passes run at once (default 1)
CAMPAIGN_RUNS=${RUNS:-runs/friction-sweep}
CAMPAIGN_OUT=${OUT:-results/friction-sweep}
CAMPAIGN_PREPARE=(--preset "${PRESET:-sweep}" --prepare-only)
CAMPAIGN_BRANCHES=()
for mu in ${MUS:-0 1.0 0.1 0.01 0.5 0.02 0.2 0.005 0.05}; do
  CAMPAIGN_BRANCHES+=("mu-$mu contact.mu=$mu split_bottom.shear_time=${SHEAR_S:-8}${RATE_HZ:+ split_bottom.rotation_hz=$RATE_HZ}")
done
campaign_analysis() {
  local logs n jobs=${ANALYSIS_JOBS:-1} running=0 failed=0
  logs=$(for n in $(campaign_branch_names); do campaign_logs "$n"; done | sort -V)
  # The sweep table, the figures and each branch's tables are independent passes over the logs:
  # ANALYSIS_JOBS of them at once (default 1; each holds one snapshot and its bins, 50-150 MB).
  wait_for_slot() {
    if [ "$running" -ge "$jobs" ]; then
      wait -n || failed=1
      running=$((running - 1))
    fi
  }
  # shellcheck disable=SC2086
  "$ANALYZE" sweep $logs --out "$CAMPAIGN_OUT" ${ANALYZE_ARGS:-} > "$CAMPAIGN_OUT/sweep-printed.txt" &
  running=$((running + 1))
  wait_for_slot
  # shellcheck disable=SC2086
  "$ANALYZE" figures $logs --out "$CAMPAIGN_OUT/figures" ${ANALYZE_ARGS:-} &
  running=$((running + 1))
  for n in $(campaign_branch_names); do
    wait_for_slot
    # shellcheck disable=SC2046,SC2086
    "$ANALYZE" fields $(campaign_logs "$n") --pdf --out "$CAMPAIGN_OUT/$n" ${ANALYZE_ARGS:-} 2> /dev/null > /dev/null &
    running=$((running + 1))
  done
  while [ "$running" -gt 0 ]; do
    wait -n || failed=1
    running=$((running - 1))
  done
  cat "$CAMPAIGN_OUT/sweep-printed.txt"
  if [ "$failed" = 1 ]; then
    echo "campaign: an analysis pass failed (output above)" >&2
    return 1
  fi
  python3 studies/friction-sweep/findings.py "$CAMPAIGN_OUT/sweep.csv" "$CAMPAIGN_OUT" > "$CAMPAIGN_OUT/findings-tables.md"
}
