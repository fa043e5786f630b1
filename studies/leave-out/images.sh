#!/usr/bin/env bash
# What a full ring saves over a sector (no periodic images): the `sweep` cell prepared as its
# 60° sector (2850 free particles, images across both faces) and as the full 360° ring (17100
# free particles, the same fill height, no images); `sim bench --from` each prepared packing
# (frictionless, at rest), alternating REPS rounds, medians. Appends to results/leave-out.md.
# Usage: studies/leave-out/images.sh SECTOR_PREPARED.mcap [REPS]   (e.g. runs/friction-sweep/prepared.mcap)
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
sector=$1
reps=${2:-3}
threads=${THREADS:-$(nproc)}
runs=${RUNS:-runs/leave-out}
mkdir -p "$runs"
cargo build --release --bin sim
sed 's/^sector_deg = 60.0/sector_deg = 360.0/; s/^particles = 2850/particles = 17100/' sim/scenes/sweep.toml > "$runs/ring.toml"
grep -q "^sector_deg = 360.0" "$runs/ring.toml" && grep -q "^particles = 17100" "$runs/ring.toml"
[ -e "$runs/ring-prepared.done" ] || {
  rm -f "$runs/ring-prepared.mcap"
  ./target/release/sim --scene "$runs/ring.toml" --prepare-only --out "$runs/ring-prepared.mcap" --threads "$threads" --quiet
  touch "$runs/ring-prepared.done"
}
: > "$runs/sector.rates"; : > "$runs/ring.rates"
for _ in $(seq "$reps"); do
  ./target/release/sim bench --from "$sector" --steps 1500 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$runs/sector.rates"
  ./target/release/sim bench --from "$runs/ring-prepared.mcap" --steps 1500 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$runs/ring.rates"
done
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
s=$(median < "$runs/sector.rates"); r=$(median < "$runs/ring.rates")
{
  echo
  echo "## Periodic images: the sweep cell as a 60° sector and as a full ring ($(date -u +%Y-%m-%d), git $(git rev-parse --short HEAD))"
  echo
  echo "\`sim bench --from\` the prepared packings (frictionless, at rest), 1500 steps, $threads threads, $reps alternated rounds, medians."
  echo
  echo "| cell | runs [particle-steps/s] | median | |"
  echo "| --- | --- | --- | --- |"
  echo "| 60° sector, 2850 free particles, images across both faces | $(paste -sd' ' "$runs/sector.rates") | $s | |"
  echo "| 360° ring, 17100 free particles, no images | $(paste -sd' ' "$runs/ring.rates") | $r | $(python3 -c "print(f'{($r / $s - 1) * 100:+.1f} %')") |"
  echo
  echo "Command: \`studies/leave-out/images.sh $sector $reps\`. Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)."
} | tee -a results/leave-out.md
