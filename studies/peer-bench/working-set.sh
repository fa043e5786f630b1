#!/usr/bin/env bash
# Is a bed step bound by memory? Two measurements on 1 thread (results/perf/memory.md):
#  1. the shared bed tiled NX x NY times along its periodic axes (the same packing, so the same
#     contacts per particle, with 2 and 4 times the working set): ns per contact of each;
#  2. two copies of the 1-thread bench side by side against one alone (do the two cores slow
#     each other?).
# Usage: studies/peer-bench/working-set.sh SIM [STEPS]   (from inside the repository; STEPS
# default 300, after 100 of warm-up; about 2 min)
set -euo pipefail
sim=$(realpath "$1"); steps=${2:-300}
root=$(git rev-parse --show-toplevel)
cd "$root"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
python3 - "$root" "$work" <<'PY'
import csv, sys
root, work = sys.argv[1], sys.argv[2]
bed = list(csv.DictReader(open(f"{root}/../shared/peers/lammps/bed.csv")))
toml = open(f"{root}/studies/peer-bench/box-bench.toml").read()
for nx, ny in ((1, 1), (2, 1), (2, 2)):
    name = f"tiled{nx}{ny}"
    with open(f"{work}/{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=bed[0].keys())
        w.writeheader()
        k = 1
        for a in range(nx):
            for b in range(ny):
                for p in bed:
                    q = dict(p, id=k, x=float(p["x"]) + 0.1 * a, y=float(p["y"]) + 0.1 * b)
                    w.writerow(q)
                    k += 1
    t = toml.replace('file = "../../../shared/peers/lammps/bed.csv"', f'file = "{name}.csv"')
    t = t.replace("max = [0.1, 0.1, 0.12]", f"max = [{0.1 * nx}, {0.1 * ny}, 0.12]")
    assert t != toml
    open(f"{work}/{name}.toml", "w").write(t)
PY
bench() { "$sim" bench --scene "$1" --steps "$steps" --warmup 100 --threads 1; }
echo "== the bed tiled along its periodic axes (1 thread)"
for s in tiled11 tiled21 tiled22; do
  bench "$work/$s.toml" | awk -v s="$s" '/^scene/ {n=$3; gsub(/\(/, "", n)}
    /particle-steps per second/ {r=$4} /ns per contact/ {c=$5} /contacts per step/ {z=$5; gsub(/\(/, "", z)}
    END {printf "%s: %s particles, %s contacts per particle, %s ns per contact, %s particle-steps/s\n", s, n, z, c, r}'
done
rate() { bench studies/peer-bench/box-bench.toml | awk '/particle-steps per second/ {print $4}'; }
echo "== one 1-thread bench alone, then two side by side (particle-steps/s)"
for round in 1 2; do
  alone=$(rate)
  a=$(mktemp); b=$(mktemp)
  rate > "$a" & rate > "$b"; wait
  echo "round $round: alone $alone; side by side $(cat "$a") $(cat "$b")"
  rm -f "$a" "$b"
done
