#!/usr/bin/env bash
# The full-size `paper` cell: preparation, a short shearing branch with dense output, then
#  - its cost (wall time per simulated second, from the RunStopped events),
#  - `sim bench --from` the prepared packing (speed of the paper cell),
#  - `analyze fields --pdf` on the branch: peak memory and contacts/s on a paper-size log.
# Usage: studies/paper-cell/run.sh     (from the repository root; SHEAR_S, THREADS override)
# Writes results/paper-cell.md. Logs in runs/paper-cell/ (resumable: finished steps are kept).
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
runs=${RUNS:-runs/paper-cell}
shear_s=${SHEAR_S:-0.3}
threads=${THREADS:-$(nproc)}
mkdir -p "$runs"
cargo build --release --bin sim
cargo build --bin analyze
sim() { ./target/release/sim --threads "$threads" --quiet "$@"; }
[ -e "$runs/prepared.done" ] || { rm -f "$runs/prepared.mcap"; sim --preset paper --prepare-only --out "$runs/prepared.mcap"; touch "$runs/prepared.done"; }
[ -e "$runs/short.done" ] || {
  rm -f "$runs/short.mcap"
  sim --from "$runs/prepared.mcap" --set split_bottom.shear_time="$shear_s" --set output.contacts_every=0.05 \
    --set output.states_every=0.05 --out "$runs/short.mcap"
  touch "$runs/short.done"
}
bench=$(./target/release/sim bench --from "$runs/short.mcap" --steps 1000 --warmup 100 --threads "$threads" 2>&1)
/usr/bin/time -v ./target/debug/analyze fields "$runs/short.mcap" --pdf --from-time 0 --out "$runs/fields" 2> "$runs/analyze.err" > /dev/null
info_prep=$(./target/debug/analyze info "$runs/prepared.mcap")
info_short=$(./target/debug/analyze info "$runs/short.mcap")
{
  echo "# The paper cell at full size"
  echo
  echo "Preset \`paper\` (90° sector, ~37000 particles, f_o = 0.01 1/s, dt = t_c/50). Preparation with"
  echo "\`sim --preset paper --prepare-only\`, then a ${shear_s}-s shearing branch with output every 0.05 s."
  echo
  echo "## Preparation log"
  echo '```'; echo "$info_prep"; echo '```'
  echo "## Shearing branch"
  echo '```'; echo "$info_short"; echo '```'
  echo "## Speed of the sheared paper cell (\`sim bench --from short.mcap --steps 1000 --threads $threads\`)"
  echo '```'; echo "$bench"; echo '```'
  echo "## Analysis of a paper-size log (\`analyze fields short.mcap --pdf --from-time 0\`, dev-profile binary)"
  echo '```'
  sed -n 's/^\(window\|bins\|contacts read\|pdf\): /\1: /p' "$runs/fields/fields.txt"
  grep -E "contacts/s" "$runs/analyze.err" || true
  grep -E "Elapsed|Maximum resident" "$runs/analyze.err"
  echo '```'
  echo
  echo "Command: \`studies/paper-cell/run.sh\` (SHEAR_S=$shear_s, $threads threads), git $(git rev-parse --short HEAD)."
  echo "Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%Y-%m-%d)."
} | tee results/paper-cell.md
