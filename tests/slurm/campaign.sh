# The tiny campaign of tests/slurm/check.sh: the tiny split-bottom cell prepared, three
# shearing branches of different lengths (the longest is the one whose time limit the test
# cuts), and an analysis that lists each branch's final state digest and runs `analyze sweep`.
CAMPAIGN_RUNS=${RUNS:?RUNS: the folder of the test campaign}
CAMPAIGN_OUT=$CAMPAIGN_RUNS/analysis
CAMPAIGN_PREPARE=(--scene tests/data/scenes/tiny-split-bottom.toml --prepare-only)
CAMPAIGN_BRANCHES=(
  "mu-0.5 contact.mu=0.5 split_bottom.shear_time=${LONG_S:-6}"
  "mu-0.1 contact.mu=0.1 split_bottom.shear_time=${MID_S:-3}"
  "mu-0 contact.mu=0 split_bottom.shear_time=0.5"
)
campaign_analysis() {
  local n
  for n in $(campaign_branch_names); do
    "$SIM" digest "$(campaign_newest_with_checkpoint "$n")" | sed "s|^|$n |"
  done > "$CAMPAIGN_OUT/digests.txt"
  # shellcheck disable=SC2046
  "$ANALYZE" sweep $(for n in $(campaign_branch_names); do campaign_logs "$n"; done) --out "$CAMPAIGN_OUT" \
    > "$CAMPAIGN_OUT/sweep-printed.txt"
}
