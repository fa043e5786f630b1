#!/usr/bin/env bash
# The paper's friction sweep on the `sweep` preset: one preparation at mu_p = 0, nine shearing
# branches from its checkpoint, then `analyze sweep` and `analyze figures` into
# results/friction-sweep/. Resumable: a branch whose log exists without its `.done` marker was
# interrupted and is continued with `sim resume` (a further part log); finished branches are kept.
#
# Usage (from the repository root):
#   studies/friction-sweep/run.sh                 # all nine values, the preset's 8 s of shearing
#   SHEAR_S=4 studies/friction-sweep/run.sh       # shorter branches
#   RATE_HZ=0.025 SHEAR_S=10 studies/friction-sweep/run.sh   # another f_o (here a quarter turn
#                                                 # at 0.025 1/s, results/friction-sweep/)
#   MUS="0 0.5" studies/friction-sweep/run.sh     # a subset
#   EXTEND_S=8 studies/friction-sweep/run.sh      # continue finished branches to 8 s of shearing
#                                                 # (a further part log each; analysis joins them)
# Environment: RUNS (log folder, default runs/friction-sweep), JOBS (branches run at once,
# default 1), THREADS (threads per branch, default all cores / JOBS), NICE (default 0),
# SKIP_SIM=1 (analysis only). On 2 cores, JOBS=2 gets about as many branches through per
# hour as one branch on both cores (≈ 5 % more at 6e4e275, 2026-12-17; ≈ 20 % more at f9ccce0,
# before the 2-thread step's waits were cut): results/paper-cell.md has the measurements.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
runs=${RUNS:-runs/friction-sweep}
shear_s=${SHEAR_S:-8}
# f_o [1/s] of the branches (default: the preset's 0.0625).
rate_set=()
if [ -n "${RATE_HZ:-}" ]; then rate_set=(--set split_bottom.rotation_hz="$RATE_HZ"); fi
mus=${MUS:-"0 1.0 0.1 0.01 0.5 0.02 0.2 0.005 0.05"}
jobs=${JOBS:-1}
threads=${THREADS:-$(( $(nproc) / jobs > 0 ? $(nproc) / jobs : 1 ))}
nice_level=${NICE:-0}
mkdir -p "$runs"
log() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$runs/timings.log"; }
sim() { nice -n "$nice_level" ./target/release/sim --threads "$threads" --quiet "$@"; }

if [ -z "${SKIP_SIM:-}" ]; then
  cargo build --release --bin sim
  if [ ! -e "$runs/prepared.done" ]; then
    rm -f "$runs/prepared.mcap"
    log "prepare: sim --preset sweep --prepare-only"
    t0=$(date +%s)
    sim --preset sweep --prepare-only --out "$runs/prepared.mcap"
    touch "$runs/prepared.done"
    log "prepare done in $(( $(date +%s) - t0 )) s"
  fi
  branch() {
    local mu=$1 base="$runs/mu-$1" t0 last k
    t0=$(date +%s)
    if [ -e "$base.mcap" ]; then
      # Interrupted: continue from the last checkpoint of the newest part.
      last=$(ls "$base".mcap "$base".part*.mcap 2>/dev/null | sort -V | tail -1 || true)
      k=$(ls "$base".part*.mcap 2>/dev/null | wc -l || true)
      log "mu=$mu: resume $last -> $base.part$((k + 1)).mcap"
      sim resume "$last" --out "$base.part$((k + 1)).mcap"
    else
      log "mu=$mu: branch, $shear_s s of shearing${RATE_HZ:+ at f_o = $RATE_HZ 1/s} ($threads threads)"
      sim --from "$runs/prepared.mcap" --set contact.mu="$mu" --set split_bottom.shear_time="$shear_s" \
        "${rate_set[@]}" --out "$base.mcap"
    fi
    touch "$base.done"
    log "mu=$mu done in $(( $(date +%s) - t0 )) s"
  }
  # Up to JOBS branches at once. A failed branch stops the script (branches already running
  # finish on their own); run it again to continue: finished branches are kept.
  running=0
  for mu in $mus; do
    [ -e "$runs/mu-$mu.done" ] && continue
    if [ "$running" -ge "$jobs" ]; then
      wait -n
      running=$((running - 1))
    fi
    branch "$mu" &
    running=$((running + 1))
  done
  while [ "$running" -gt 0 ]; do
    wait -n
    running=$((running - 1))
  done
  if [ -n "${EXTEND_S:-}" ]; then
    for mu in $mus; do
      base="$runs/mu-$mu"
      [ -e "$base.done" ] && [ ! -e "$base.extend-$EXTEND_S.done" ] || continue
      last=$(ls "$base".mcap "$base".part*.mcap 2>/dev/null | sort -V | tail -1 || true)
      k=$(ls "$base".part*.mcap 2>/dev/null | wc -l || true)
      t0=$(date +%s)
      log "mu=$mu: extend $last to $EXTEND_S s of shearing -> $base.part$((k + 1)).mcap"
      sim --from "$last" --set split_bottom.shear_time="$EXTEND_S" --out "$base.part$((k + 1)).mcap"
      touch "$base.extend-$EXTEND_S.done"
      log "mu=$mu extended in $(( $(date +%s) - t0 )) s"
    done
  fi
fi

# Analysis: the sweep table (band averages, PDF summaries) and the figures. Extra analyze
# options (e.g. --from-time, --dr) can be passed in ANALYZE_ARGS.
out=${OUT:-results/friction-sweep}
mkdir -p "$out"
cargo build --bin analyze
logs=$(ls "$runs"/mu-*.mcap | sort -V)
t0=$(date +%s)
# shellcheck disable=SC2086
./target/debug/analyze sweep $logs --out "$out" ${ANALYZE_ARGS:-} | tee "$out/sweep-printed.txt"
# shellcheck disable=SC2086
./target/debug/analyze figures $logs --out "$out/figures" ${ANALYZE_ARGS:-}
# Per-mu fields, band fits and PDF tables.
for mu in $mus; do
  # shellcheck disable=SC2086
  ./target/debug/analyze fields $(ls "$runs"/mu-"$mu".mcap "$runs"/mu-"$mu".part*.mcap 2>/dev/null) --pdf \
    --out "$out/mu-$mu" ${ANALYZE_ARGS:-} 2> /dev/null
done
python3 studies/friction-sweep/findings.py "$out/sweep.csv" "$out" > "$out/findings-tables.md"
log "analysis done in $(( $(date +%s) - t0 )) s -> $out"
cp "$runs/timings.log" "$out/timings.log"
