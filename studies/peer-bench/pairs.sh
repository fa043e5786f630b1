#!/usr/bin/env bash
# Paired A/B timing on the shared bed: each round runs A once and B once (the order swapped
# every round) and keeps the ratio B/A of that round; prints every ratio and their median.
# A ratio of two runs a minute apart is less exposed to the machine's drift than a ratio of
# medians (ab.sh), but on these VMs single ratios still spread by ±15 %: only a median over
# several rounds counts, and a change below ≈ 5 % stays unresolved.
# Usage: studies/peer-bench/pairs.sh SIM_A SIM_B [ROUNDS] [STEPS] [THREADS_A] [THREADS_B]
#   (from the repository root; defaults 8 rounds, 600 steps after 100 of warm-up, 1 thread each).
# The parallel efficiency of one binary: pairs.sh SIM SIM 8 1000 1 2 (the ratio is 2-thread
# over 1-thread speed; 2.0 is perfect scaling).
# SCENE overrides what is run (default the shared bed): e.g.
#   SCENE="--from runs/paper-cell/short.mcap" pairs.sh A B 8 600      (the sheared paper cell)
set -euo pipefail
a=$1; b=$2; rounds=${3:-8}; steps=${4:-600}; ta=${5:-1}; tb=${6:-$ta}
scene=${SCENE:---scene studies/peer-bench/box-bench.toml}
raw=$(mktemp); trap 'rm -f "$raw"' EXIT
rate() {
  # shellcheck disable=SC2086 # SCENE is an option and its value
  "$1" bench $scene --steps "$steps" --warmup 100 --threads "$2" | awk '/particle-steps per second/ {print $4}'
}
for r in $(seq "$rounds"); do
  if [ $((r % 2)) = 1 ]; then order="A B"; else order="B A"; fi
  for w in $order; do
    if [ "$w" = A ]; then echo "A $r $(rate "$a" "$ta")"; else echo "B $r $(rate "$b" "$tb")"; fi >> "$raw"
  done
done
python3 - "$raw" <<'PY'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    w, r, v = line.split()
    runs.setdefault(int(r), {})[w] = float(v)
ratios = [runs[r]["B"] / runs[r]["A"] for r in sorted(runs)]
med = lambda w: statistics.median(runs[r][w] for r in runs)
print("ratios B/A:", " ".join(f"{x:.3f}" for x in ratios))
print(f"median B/A {statistics.median(ratios):.3f} over {len(ratios)} rounds; median A {med('A'):.3e}, B {med('B'):.3e} particle-steps/s")
PY
