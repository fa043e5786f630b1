#!/usr/bin/env bash
# What limits scaling beyond the cores we have (results/perf/scaling-model.md): one 1-thread
# `sim bench --on-cpu --ranges 1,2,4,...` whose timed stretches take the range counts in turn
# (the work, cross pairs and serial parts of an R-thread step, done by one thread, all in the
# same minutes), wall-time benches at 1 and 2 threads, then studies/scaling-model/model.py.
# Usage: studies/scaling-model/run.sh LOG [OUT_DIR]
#   LOG: a log to bench from (`sim bench --from LOG`), or preset:NAME for a fresh scene.
#   OUT_DIR (default /tmp/scaling-model): the bench outputs and table.md.
# Environment: SIM (default ./target/debug/sim), STEPS (3000: 5 stretches of 100 per count),
# WARMUP (100), RANGES (1,2,4,8,16,32), BUILDS (5: list builds of the final state timed), E2
# (a measured 2-thread efficiency to calibrate with, instead of this script's 2-thread bench),
# BUILDS_PER_1000 (list builds per 1000 steps for the model; default: the runs'), NICE (10).
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
log=${1:?usage: studies/scaling-model/run.sh LOG [OUT_DIR]}
out=${2:-/tmp/scaling-model}
sim=${SIM:-./target/debug/sim}
ranges=${RANGES:-1,2,4,8,16,32}
mkdir -p "$out"
case "$log" in
  preset:*) source=(--preset "${log#preset:}") ;;
  *) source=(--from "$log") ;;
esac
bench() { nice -n "${NICE:-10}" "$sim" bench "${source[@]}" --warmup "${WARMUP:-100}" "$@"; }
echo "[$(date +%T)] 1 thread, ranges $ranges in turn" >&2
bench --threads 1 --on-cpu --steps "${STEPS:-3000}" --ranges "$ranges" --split-report "$ranges" \
  --builds "${BUILDS:-5}" > "$out/turns.txt" 2> "$out/turns.err"
if [ -z "${E2:-}" ]; then
  for t in 1 2; do
    echo "[$(date +%T)] $t thread(s), wall time" >&2
    bench --threads "$t" --steps 500 > "$out/t$t.txt" 2> "$out/t$t.err"
  done
fi
grep -h "state digest" "$out"/*.txt >&2
python3 studies/scaling-model/model.py "$out" ${E2:+--e2 "$E2"} ${BUILDS_PER_1000:+--builds-per-1000 "$BUILDS_PER_1000"} \
  | tee "$out/table.md"
