#!/usr/bin/env bash
# Instructions per step of LAMMPS on the shared bed (1 rank), counted by valgrind (callgrind) as
# studies/peer-bench/instructions.sh counts shearcell's: the count of a run with STEPS+10 timed
# steps minus that of one with 10, over STEPS (default 100); reading the bed and the 200 warm-up
# steps of ../shared/peers/lammps/in.bench* cancel. Also prints the pair style's share. Compare
# with instructions.sh's figure for `sim` (51.17 M per step at bb04372, 49.10 M at c9f1b2c): the two codes' counts
# and speeds together give their instructions per cycle. ~5 min per input under valgrind.
# Usage: studies/peer-bench/lammps-instructions.sh [classic|granular] (default classic:
#   gran/hooke/history; granular: pair granular with the paper's law). Needs apt-get install -y lammps.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
peers="$root/../shared/peers/lammps"
steps=${STEPS:-100}
input=$([ "${1:-classic}" = granular ] && echo in.bench || echo in.bench.classic)
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 2; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cp "$peers/settled.data" "$peers/$input" "$work/"
cd "$work"
count() {
  valgrind --tool=callgrind --callgrind-out-file="cg.$1" lmp -in "$input" -var steps "$1" -screen none -log "log.$1" \
    >/dev/null 2>"err.$1"
  awk '/I +refs/ {gsub(",", "", $4); print $4}' "err.$1"
}
a=$(count 10); b=$(count $((steps + 10)))
pair() { callgrind_annotate "cg.$1" 2>/dev/null | awk '/::compute\(int, int\)/ {gsub(",", "", $1); print $1; exit}'; }
pa=$(pair 10); pb=$(pair $((steps + 10)))
python3 -c "print(f'lammps $input: {($b - $a) / $steps / 1e6:.2f}M instructions per step over $steps steps ({($b - $a) / $steps / 38148:.0f} per particle-step), of which the pair style {($pb - $pa) / $steps / 1e6:.2f}M')"
