#!/usr/bin/env bash
# The steady window's rule on the sweep cell: the μ_p = 1 branch of results/friction-sweep/ run
# again from a fresh preparation (the same scene and --set values: the same bits), then analysed
# at the rule of the committed tables (MSER on the kinetic energy and the contact count) and at
# analyze's default (also the elastic energy and the wall power), into
# results/friction-sweep/window-rule/. window_rule.py checks that the first reproduces the
# committed row and prints what the default rule changes.
#
# Usage (from the repository root): studies/friction-sweep/window-rule.sh
#   (≈ 27 min on one core: a 51-s preparation and a 1533-s branch at 0010bc5). MUS="1.0 0.1"
#   adds branches; RUNS (default runs/fs-rule), THREADS (default 1), NICE (default 0).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
runs=${RUNS:-runs/fs-rule}
out=results/friction-sweep/window-rule
ANALYZE=${ANALYZE:-target/debug/analyze}
MUS=${MUS:-1.0} RATE_HZ=0.01 SHEAR_S=25 RUNS=$runs SKIP_ANALYSIS=1 THREADS=${THREADS:-1} JOBS=1 \
  ANALYZE=$ANALYZE studies/friction-sweep/run.sh
for mu in ${MUS:-1.0}; do
  "$ANALYZE" sweep "$runs/mu-$mu"*.mcap --transient-series kinetic,contacts --out "$out/mu-$mu/kinetic-contacts" > /dev/null
  "$ANALYZE" sweep "$runs/mu-$mu"*.mcap --out "$out/mu-$mu/default" > /dev/null
  "$ANALYZE" info "$runs/mu-$mu.mcap" > "$out/mu-$mu/info.txt"
done
find "$out" -name '*.parquet' -delete
python3 studies/friction-sweep/window_rule.py "$out" results/friction-sweep/sweep.csv > "$out/README.md"
