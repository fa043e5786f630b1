#!/usr/bin/env bash
# Instructions per step of the shared bed on 1 thread, counted by valgrind (callgrind): the
# count of a STEPS+10-step bench minus that of a 10-step one, over STEPS (default 480, so that
# the list's rebuilds, 100+ steps apart since the far-mover check, are averaged over several);
# the setup (reading the bed, the first build) cancels. Deterministic to a few parts in 1e4,
# unlike the wall time of these noisy machines: use it to see whether a change removed work,
# and ab.sh for whether it is faster.
# Usage: studies/peer-bench/instructions.sh SIM [SIM ...]   (from the repository root; ~1.5 min
# each; STEPS=60 for a quick look)
set -euo pipefail
scene=studies/peer-bench/box-bench.toml
steps=${STEPS:-480}
ir() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" bench --scene "$scene" --steps "$2" --warmup 0 --threads 1 2>&1 \
    | awk '/I +refs/ {gsub(",", "", $4); print $4}'
}
for bin in "$@"; do
  a=$(ir "$bin" 10); b=$(ir "$bin" $((steps + 10)))
  python3 -c "print(f'$bin: {($b - $a) / $steps / 1e6:.2f}M instructions per step over $steps steps ({($b - $a) / $steps / 38148:.0f} per particle-step)')"
done
