# The sector reduction of the friction sweep, measured alone: the `sweep` cell (half the paper's
# geometry) in the paper's 90° sector instead of its 60° (studies/sector/sweep-90.toml, 4407
# particles), prepared the same way and sheared at μ_p = 0.1 and the paper's f_o = 0.01 1/s for
# the sweep's 25 s, then compared band observable by band observable with the 60° branch in
# results/friction-sweep/. A campaign description (studies/campaign/campaign.sh); run it with
#   THREADS=1 studies/campaign/local.sh studies/sector/campaign.sh
# (≈ 45 min on one core of the 2-core VM while the other is busy). MUS="0.1 1.0" adds branches.
CAMPAIGN_RUNS=${RUNS:-runs/sector}
CAMPAIGN_OUT=${OUT:-results/sector}
CAMPAIGN_PREPARE=(--scene studies/sector/sweep-90.toml --prepare-only)
CAMPAIGN_BRANCHES=()
for mu in ${MUS:-0.1}; do
  CAMPAIGN_BRANCHES+=("mu-$mu contact.mu=$mu split_bottom.shear_time=25 split_bottom.rotation_hz=0.01")
done
campaign_analysis() {
  local n l
  for n in $(campaign_branch_names); do
    # shellcheck disable=SC2046
    "$ANALYZE" fields $(campaign_logs "$n") --pdf --out "$CAMPAIGN_OUT/$n" > /dev/null
    # shellcheck disable=SC2046
    "$ANALYZE" sweep $(campaign_logs "$n") --out "$CAMPAIGN_OUT/$n/sweep" > /dev/null
    # At the window rule of the 60° tables (MSER on the kinetic energy and the contact count
    # only), for the comparison.
    # shellcheck disable=SC2046
    "$ANALYZE" sweep $(campaign_logs "$n") --transient-series kinetic,contacts \
      --out "$CAMPAIGN_OUT/$n/sweep-kinetic-contacts" > /dev/null
    : > "$CAMPAIGN_OUT/$n/info.txt"
    for l in $(campaign_logs "$n"); do "$ANALYZE" info "$l" >> "$CAMPAIGN_OUT/$n/info.txt"; done
    find "$CAMPAIGN_OUT/$n" -name '*.parquet' -delete
  done
  python3 studies/sector/compare.py "$CAMPAIGN_OUT" results/friction-sweep > "$CAMPAIGN_OUT/sector-60-90.md"
}
