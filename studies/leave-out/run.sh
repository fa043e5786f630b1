#!/usr/bin/env bash
# What leaving out unneeded work saves, and what writing the log costs (issues 7, 8):
#  1. static against moving walls: `sim bench` on the shared bed (box-bench.toml) with the floor
#     moving at 0.05 m/s and with the same floor at rest (kinematics skipped);
#  2. the log: 0.2 s of shearing of the `sweep` cell branched from PREPARED with particle and
#     contact snapshots off, every 0.1 s (the sweep's analysis cadence) and every 0.01 s.
#  3. periodic images: a sector against a full ring (see below).
# Alternating A B A B for REPS rounds on THREADS threads; medians. Appends to
# results/leave-out.md. Usage: studies/leave-out/run.sh PREPARED.mcap [REPS]
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
prepared=$1
reps=${2:-3}
threads=${THREADS:-$(nproc)}
cargo build --release --bin sim
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
sed 's/velocity = \[0.05, 0.0, 0.0\]/velocity = [0.0, 0.0, 0.0]/' studies/peer-bench/box-bench.toml > "$work/static.toml"
sed -i 's|file = "../../../shared/peers/lammps/bed.csv"|file = "'"$root"'/../shared/peers/lammps/bed.csv"|' "$work/static.toml"
grep -q "velocity = \[0.0, 0.0, 0.0\]" "$work/static.toml"
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
: > "$work/moving"; : > "$work/static"
for _ in $(seq "$reps"); do
  ./target/release/sim bench --scene studies/peer-bench/box-bench.toml --steps 1500 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$work/moving"
  ./target/release/sim bench --scene "$work/static.toml" --steps 1500 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$work/static"
done
: > "$work/off"; : > "$work/every0.1"; : > "$work/every0.01"
for _ in $(seq "$reps"); do
  for v in off every0.1 every0.01; do
    case $v in off) e=0 ;; every0.1) e=0.1 ;; every0.01) e=0.01 ;; esac
    rm -f "$work/b.mcap"
    ./target/release/sim --from "$prepared" --set split_bottom.shear_time=0.2 --set output.states_every=$e \
      --set output.contacts_every=$e --out "$work/b.mcap" --threads "$threads" --quiet 2> "$work/err"
    sed -n 's/.*steps, t = .* s, \([0-9.]*\) s wall.*/\1/p' "$work/err" >> "$work/$v"
    [ "$v" = every0.01 ] && du -k "$work/b.mcap" | cut -f1 > "$work/size0.01"
    [ "$v" = every0.1 ] && du -k "$work/b.mcap" | cut -f1 > "$work/size0.1"
  done
done
# 3. Periodic images: the tiny split-bottom cell as a 60° sector (images across its faces) and
#    as a full ring with six times the particles (no images), each benched from its own
#    prepared packing; the rates per particle compare (both fit in cache).
tiny=tests/data/scenes/tiny-split-bottom.toml
sed 's/^sector_deg = 60.0/sector_deg = 360.0/; s/^particles = 300/particles = 1800/' "$tiny" > "$work/ring.toml"
grep -q "^sector_deg = 360.0" "$work/ring.toml"
./target/release/sim --scene "$tiny" --prepare-only --out "$work/sector-prep.mcap" --threads "$threads" --quiet 2>/dev/null
./target/release/sim --scene "$work/ring.toml" --prepare-only --out "$work/ring-prep.mcap" --threads "$threads" --quiet 2>/dev/null
: > "$work/sector"; : > "$work/ring"
for _ in $(seq "$reps"); do
  ./target/release/sim bench --from "$work/sector-prep.mcap" --steps 3000 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$work/sector"
  ./target/release/sim bench --from "$work/ring-prep.mcap" --steps 3000 --threads "$threads" | awk '/particle-steps per second/ {print $4}' >> "$work/ring"
done
sec=$(median < "$work/sector"); ring=$(median < "$work/ring")
mv_=$(median < "$work/moving"); st=$(median < "$work/static")
off=$(median < "$work/off"); e1=$(median < "$work/every0.1"); e2=$(median < "$work/every0.01")
{
  echo
  echo "## Static walls and the cost of writing the log ($(date -u +%Y-%m-%d), git $(git rev-parse --short HEAD))"
  echo
  echo "Alternated $reps rounds, $threads threads, medians (Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs))."
  echo
  echo "| case | runs | median | |"
  echo "| --- | --- | --- | --- |"
  echo "| shared bed, floor moving at 0.05 m/s | $(paste -sd' ' "$work/moving") | $mv_ particle-steps/s | |"
  echo "| shared bed, floor at rest (kinematics skipped) | $(paste -sd' ' "$work/static") | $st particle-steps/s | $(python3 -c "print(f'{($st / $mv_ - 1) * 100:+.1f} %')") |"
  echo "| tiny cell, 60° sector, 300 free particles (periodic images) | $(paste -sd' ' "$work/sector") | $sec particle-steps/s | |"
  echo "| tiny cell, full ring, 1800 free particles (no images) | $(paste -sd' ' "$work/ring") | $ring particle-steps/s | $(python3 -c "print(f'{($ring / $sec - 1) * 100:+.1f} %')") |"
  echo "| sweep cell, 0.2 s of shear, no particle/contact snapshots | $(paste -sd' ' "$work/off") s | $off s wall | |"
  echo "| the same, snapshots every 0.1 s (sweep analysis cadence) | $(paste -sd' ' "$work/every0.1") s | $e1 s wall | $(python3 -c "print(f'{($e1 / $off - 1) * 100:+.1f} %')"), log $(cat "$work/size0.1") KiB |"
  echo "| the same, snapshots every 0.01 s | $(paste -sd' ' "$work/every0.01") s | $e2 s wall | $(python3 -c "print(f'{($e2 / $off - 1) * 100:+.1f} %')"), log $(cat "$work/size0.01") KiB |"
  echo
  echo "Command: \`studies/leave-out/run.sh $prepared $reps\`. Diagnostics (every 0.05 s) and checkpoints (every 1 s) are on in all log runs."
} | tee -a results/leave-out.md
