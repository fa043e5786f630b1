# The rate study in the `sweep` cell as a campaign (studies/campaign/campaign.sh says the
# format): one preparation of the `sweep` preset (as studies/friction-sweep/campaign.sh makes
# it), then shearing branches at mu_p x f_o, each sheared to the same strain, a quarter turn of
# the outer part (shear_time = 0.25 / f_o: 4 s at 0.0625 1/s, 10 s at 0.025, 25 s at 0.01, the
# paper's rate). Every branch is analysed with the same options (`analyze fields --pdf` and a
# one-row `analyze sweep`), and its outputs are written to results/rate-study/runs/mu-M_fo-F/
# with the log's scene and git revision (`analyze info`), so that studies/rate-study/table.py
# rebuilds the rate table and its figure from what is committed, without the logs.
#
# Variables: RUNS_LIST (the branches as mu:f_o pairs, in the order they run, the most telling
# first), ANALYSE_LIST (those analysed; default RUNS_LIST, e.g. fewer where more branches were run
# for another study), RUNS (default runs/rate-study), OUT (default results/rate-study).
CAMPAIGN_RUNS=${RUNS:-runs/rate-study}
CAMPAIGN_OUT=${OUT:-results/rate-study}
CAMPAIGN_PREPARE=(--preset sweep --prepare-only)
RATE_STUDY_LIST=${RUNS_LIST:-"0:0.01 0.01:0.01 0:0.025 0.01:0.025 0:0.0625 0.01:0.0625 0.1:0.0625 1.0:0.0625 0.1:0.025 1.0:0.025 0.1:0.01 1.0:0.01"}
CAMPAIGN_BRANCHES=()
for pair in $RATE_STUDY_LIST; do
  mu=${pair%%:*} fo=${pair##*:}
  CAMPAIGN_BRANCHES+=("mu-${mu}_fo-$fo contact.mu=$mu split_bottom.rotation_hz=$fo split_bottom.shear_time=$(python3 -c "print(round(0.25 / $fo, 9))")")
done
campaign_analysis() {
  local pair name dir logs l
  for pair in ${ANALYSE_LIST:-$RATE_STUDY_LIST}; do
    name="mu-${pair%%:*}_fo-${pair##*:}"
    campaign_done "$name" || continue
    dir="$CAMPAIGN_OUT/runs/$name"
    logs=$(campaign_logs "$name")
    mkdir -p "$dir"
    # shellcheck disable=SC2086
    nice -n "$NICE" "$ANALYZE" fields $logs --pdf --out "$dir" 2> /dev/null > /dev/null
    # shellcheck disable=SC2086
    nice -n "$NICE" "$ANALYZE" sweep $logs --out "$dir/sweep" > /dev/null
    : > "$dir/info.txt"
    for l in $logs; do "$ANALYZE" info "$l" >> "$dir/info.txt"; done
    campaign_log "$name analysed -> $dir"
  done
  # The table and figure: polars and matplotlib in a virtual environment of their own.
  if [ ! -x runs/venv/bin/python ]; then
    python3 -m venv runs/venv
    runs/venv/bin/pip install --quiet --disable-pip-version-check polars matplotlib
  fi
  runs/venv/bin/python studies/rate-study/table.py "$CAMPAIGN_OUT"
}
