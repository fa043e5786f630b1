#!/usr/bin/env bash
# Error against run time on the demo cell (issue #8): one preparation, then shearing branches
# with t_c/dt from 10 to 200 (same state, same 1 s of shear, same mu_p), analysed over the
# MSER window and over shorter windows at the end. For each (dt, window): the wall time, the
# energy-audit residual, the deviation of p, mu_macro, F_v, coordination and the force-PDF
# moments from the finest run with the longest window, and their standard errors. Runs of
# 0.4 and 0.6 s are read off the same branches as their first 0.2 + TAU seconds.
# Usage: studies/error-vs-runtime/run.sh     (from the repository root; RATIOS, SHEAR_S,
# THREADS, NICE override). Writes results/error-vs-runtime/ (table.md, sweep CSVs, plot).
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
runs=${RUNS:-runs/error-vs-runtime}
out=${OUT:-results/error-vs-runtime}
ratios=${RATIOS:-"10 20 35 50 100 200"}
shear_s=${SHEAR_S:-1.0}
threads=${THREADS:-$(nproc)}
mkdir -p "$runs" "$out"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -c "import matplotlib" 2>/dev/null || .venv/bin/pip install --quiet matplotlib
cargo build --release --bin sim
cargo build --bin analyze
sim() { nice -n "${NICE:-0}" ./target/release/sim --threads "$threads" --quiet "$@"; }
[ -e "$runs/prepared.done" ] || { rm -f "$runs/prepared.mcap"; sim --preset demo --prepare-only --out "$runs/prepared.mcap"; touch "$runs/prepared.done"; }
for q in $ratios; do
  f=$(python3 -c "print(1 / $q)")
  log="$runs/tc-over-dt-$q.mcap"
  [ -e "$log.done" ] && continue
  rm -f "$log"
  echo "[$(date -u +%H:%M:%S)] t_c/dt = $q"
  sim --from "$runs/prepared.mcap" --set time.dt_over_tc="$f" --set split_bottom.shear_time="$shear_s" \
    --set output.contacts_every=0.02 --set output.states_every=0.02 --out "$log"
  touch "$log.done"
done
logs=$(ls "$runs"/tc-over-dt-*.mcap | sort -V)
# shellcheck disable=SC2086
./target/debug/analyze sweep $logs --out "$out/window-mser" > /dev/null
# Shorter runs: windows of TAU seconds that start 0.2 s after the shear starts (the band has
# formed by then: the MSER starts lie 0.09-0.2 s after it), i.e. what a run of 0.2 + TAU s gives.
start=$(python3 -c "import csv; r = next(csv.DictReader(open('$out/window-mser/sweep.csv'))); print(float(r['window_to_s']) - float(r['shear_s']) + 0.2)")
for tau in 0.2 0.4; do
  rm -rf "$out/window-$tau"
  # shellcheck disable=SC2086
  ./target/debug/analyze sweep $logs --from-time "$start" --to-time "$(python3 -c "print($start + $tau)")" --out "$out/window-$tau" > /dev/null
done
.venv/bin/python studies/error-vs-runtime/summarize.py "$out" "$shear_s" | tee "$out/README.md"
{
  echo
  echo "Command: \`studies/error-vs-runtime/run.sh\` (RATIOS=\"$ratios\", SHEAR_S=$shear_s, $threads threads), git $(git rev-parse --short HEAD)."
  echo "Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%Y-%m-%d)."
} | tee -a "$out/README.md"
