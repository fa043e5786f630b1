#!/usr/bin/env bash
# Peer benchmark on the shared bed (../shared/peers/): LAMMPS (pair granular with the paper's
# law, and gran/hooke/history), LIGGGHTS (if installed) and shearcell (`sim bench`), same
# packing, law, dt and steps, on 1 and 2 cores, alternating A B A B for REPS rounds; writes
# results/peer-bench.md (or OUT) with the medians, the ratios to shearcell (of the medians, and
# of each round's rates, whose median and range say more on these noisy VMs) and every rate.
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
    echo "shearcell $cores $rate $rep" >> "$raw"
  done
  "$peers/lammps/run-bench.sh" "$steps" 1 2 | while read -r code style ranks _ _ r; do
    echo "lammps-${style} ${ranks#ranks=} ${r#particle_steps_per_s=} $rep" >> "$raw"
  done
  if command -v liggghts >/dev/null; then
    "$peers/liggghts/run-bench.sh" "$steps" 1 2 | while read -r code style ranks _ _ r; do
      echo "liggghts-${style} ${ranks#ranks=} ${r#particle_steps_per_s=} $rep" >> "$raw"
    done
  fi
done
python3 - "$raw" "$steps" "$reps" > "${OUT:-results/peer-bench.md}" <<'PY'
import statistics, sys, subprocess
raw, steps, reps = sys.argv[1], sys.argv[2], sys.argv[3]
rates, by_round = {}, {}
for line in open(raw):
    code, cores, rate, rnd = line.split()
    rates.setdefault((code, int(cores)), []).append(float(rate))
    by_round[(code, int(cores), int(rnd))] = float(rate)
ours = {c: statistics.median(rates[("shearcell", c)]) for c in (1, 2)}
print("# Peer benchmark on the shared bed (38148 spheres, paper law, dt = 8 us)\n")
print(f"{steps} timed steps after 200 warm-up, {reps} alternating rounds; medians of particle-steps per second; ratio = code / shearcell at the same core count: of the medians, and of the two rates of each round (their median and range).\n")
print("| code | cores | runs | median particle-steps/s | ratio to shearcell | per-round ratios: median (range) |")
print("| --- | --- | --- | --- | --- | --- |")
order = sorted(rates.items(), key=lambda kv: (kv[0][1], kv[0][0] != "shearcell", kv[0][0]))
for (code, cores), v in order:
    m = statistics.median(v)
    rs = [by_round[(code, cores, r)] / by_round[("shearcell", cores, r)] for r in range(1, int(reps) + 1)
          if (code, cores, r) in by_round and ("shearcell", cores, r) in by_round]
    per_round = f"{statistics.median(rs):.2f} ({min(rs):.2f}–{max(rs):.2f})" if rs else "–"
    print(f"| {code} | {cores} | {len(v)} | {m:.3e} | {m / ours[cores]:.2f} | {per_round} |")
# "AMD EPYC" alone names several of the machines this project was measured on: family, model and caches too.
cpu_info = dict(l.split(':', 1) for l in subprocess.run(['lscpu'], capture_output=True, text=True).stdout.splitlines() if ':' in l)
field = lambda k: cpu_info.get(k, '?').strip()
cpu = f"{field('Model name')} (family {field('CPU family')}, model {field('Model')}; L1d, L2, L3: {field('L1d cache')}, {field('L2 cache')}, {field('L3 cache')}; {field('CPU(s)')} CPUs)"
rev = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True).stdout.strip()
print(f"\nCommands: `studies/peer-bench/run.sh {steps} {reps}`; shearcell `sim bench --scene studies/peer-bench/box-bench.toml --steps {steps} --threads N` (git {rev}); LAMMPS and LIGGGHTS through `../shared/peers/*/run-bench.sh {steps} 1 2`.")
print(f"Machine: {cpu}; the same runs differ by 20 % between a quiet and a busy machine, so only the ratios of one run of this script count.")
print("\nEvery rate [particle-steps/s], by round:\n")
print("| code | cores | " + " | ".join(f"round {r}" for r in range(1, int(reps) + 1)) + " |")
print("| --- | --- | " + " | ".join("---" for _ in range(int(reps))) + " |")
for (code, cores), _ in order:
    cells = [f"{by_round[(code, cores, r)]:.3e}" if (code, cores, r) in by_round else "–" for r in range(1, int(reps) + 1)]
    print(f"| {code} | {cores} | " + " | ".join(cells) + " |")
PY
cat results/peer-bench.md
