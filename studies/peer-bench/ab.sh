#!/usr/bin/env bash
# A/B timing of two sim binaries on the shared bed, alternating A B A B, at 1 and 2 threads;
# prints the median particle-steps per second of each and the ratio B/A. The machines here are
# noisy (the same binary varies by 30 % between runs): only medians of alternated runs count.
# Usage: studies/peer-bench/ab.sh SIM_A SIM_B [STEPS] [ROUNDS]     (from the repository root)
set -euo pipefail
a=$1; b=$2; steps=${3:-1000}; rounds=${4:-5}
scene=studies/peer-bench/box-bench.toml
raw=$(mktemp); trap 'rm -f "$raw"' EXIT
for r in $(seq "$rounds"); do
  for t in 1 2; do
    for which in A B; do
      bin=$a; [ "$which" = B ] && bin=$b
      rate=$("$bin" bench --scene "$scene" --steps "$steps" --threads "$t" | awk '/particle-steps per second/ {print $4}')
      echo "$which $t $rate" >> "$raw"
    done
  done
done
python3 - "$raw" <<'PY'
import statistics, sys
rates = {}
for line in open(sys.argv[1]):
    w, t, r = line.split()
    rates.setdefault((w, int(t)), []).append(float(r))
for t in (1, 2):
    a, b = statistics.median(rates[("A", t)]), statistics.median(rates[("B", t)])
    print(f"threads {t}: A {a:.3e}  B {b:.3e}  B/A {b / a:.3f}  (runs {len(rates[('A', t)])}; A {min(rates[('A', t)]):.2e}..{max(rates[('A', t)]):.2e}, B {min(rates[('B', t)]):.2e}..{max(rates[('B', t)]):.2e})")
PY
