#!/usr/bin/env bash
# Peer benchmark on the shared bed (../shared/peers/): LAMMPS (pair granular with the paper's
# law, and gran/hooke/history), LIGGGHTS (if installed) and shearcell (`sim bench`), same
# packing, law, dt and steps, on 1 and 2 cores, alternating A B A B for REPS rounds; writes
# results/peer-bench.md with the medians and the ratios to shearcell.
# Usage: studies/peer-bench/run.sh [STEPS] [REPS]        (from the repository root)
# Needs: apt-get install -y lammps (and liggghts for its rows).
set -euo pipefail
root=$(git rev-parse --show-toplevel)
peers="$root/../shared/peers"
steps=${1:-2000}
reps=${2:-2}
cd "$root"
cargo build --release --bin sim
raw=$(mktemp)
trap 'rm -f "$raw"' EXIT
for rep in $(seq "$reps"); do
  for cores in 1 2; do
    rate=$(./target/release/sim bench --scene studies/peer-bench/box-bench.toml --steps "$steps" --threads "$cores" | awk '/particle-steps per second/ {print $4}')
    echo "shearcell $cores $rate" >> "$raw"
  done
  "$peers/lammps/run-bench.sh" "$steps" 1 2 | while read -r code style ranks _ _ r; do
    echo "lammps-${style} ${ranks#ranks=} ${r#particle_steps_per_s=}" >> "$raw"
  done
  if command -v liggghts >/dev/null; then
    "$peers/liggghts/run-bench.sh" "$steps" 1 2 | while read -r code style ranks _ _ r; do
      echo "liggghts-${style} ${ranks#ranks=} ${r#particle_steps_per_s=}" >> "$raw"
    done
  fi
done
python3 - "$raw" "$steps" "$reps" > results/peer-bench.md <<'PY'
import statistics, sys, subprocess
raw, steps, reps = sys.argv[1], sys.argv[2], sys.argv[3]
rates = {}
for line in open(raw):
    code, cores, rate = line.split()
    rates.setdefault((code, int(cores)), []).append(float(rate))
ours = {c: statistics.median(rates[("shearcell", c)]) for c in (1, 2)}
print("# Peer benchmark on the shared bed (38148 spheres, paper law, dt = 8 us)\n")
print(f"{steps} timed steps after 200 warm-up, {reps} alternating rounds; medians of particle-steps per second; ratio = code / shearcell at the same core count.\n")
print("| code | cores | runs | median particle-steps/s | ratio to shearcell |")
print("| --- | --- | --- | --- | --- |")
for (code, cores), v in sorted(rates.items(), key=lambda kv: (kv[0][1], kv[0][0] != "shearcell", kv[0][0])):
    m = statistics.median(v)
    print(f"| {code} | {cores} | {len(v)} | {m:.3e} | {m / ours[cores]:.2f} |")
cpu = next((l.split(':', 1)[1].strip() for l in open('/proc/cpuinfo') if l.startswith('model name')), '?')
rev = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True).stdout.strip()
print(f"\nCommands: `studies/peer-bench/run.sh {steps} {reps}`; shearcell `sim bench --scene studies/peer-bench/box-bench.toml --steps {steps} --threads N` (git {rev}); LAMMPS and LIGGGHTS through `../shared/peers/*/run-bench.sh {steps} 1 2`.")
print(f"Machine: {cpu}; the same runs differ by 20 % between a quiet and a busy machine, so only the ratios of one run of this script count.")
PY
cat results/peer-bench.md
