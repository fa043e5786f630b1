#!/usr/bin/env bash
# Cross-check of shearcell against LAMMPS on the shared bed (../shared/peers/lammps/):
# per-particle forces and torques at step 0 and step 10 (in.forces), and kinetic energies and
# coordination number along 2000 steps (in.crosscheck), same law, dt, packing and boundaries.
# Needs Debian's lammps (apt-get install -y lammps). Writes results/lammps-crosscheck.md.
# Usage: studies/lammps-crosscheck/run.sh            (from the repository root)
set -euo pipefail
root=$(git rev-parse --show-toplevel)
here="$root/studies/lammps-crosscheck"
peers="$root/../shared/peers/lammps"
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 2; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cp "$peers/settled.data" "$peers/in.forces" "$here/in.crosscheck" "$work/"
(cd "$work" && lmp -in in.forces -log log.forces -screen none && lmp -in in.crosscheck -log log.crosscheck -screen none)
cargo build --release -p shearcell-sim --example crosscheck
"$root/target/release/examples/crosscheck" "$here/box.toml" "$work/ours" --steps 2000 --dump-step 10 --thermo 500
out="$root/results/lammps-crosscheck.md"
mkdir -p "$root/results"
{
  python3 "$here/compare.py" "$work" "$work/ours" || status=$?
  echo
  echo "Commands: \`studies/lammps-crosscheck/run.sh\` (LAMMPS: \`lmp -in in.forces\`, \`lmp -in in.crosscheck\`; shearcell: \`cargo run --release -p shearcell-sim --example crosscheck -- studies/lammps-crosscheck/box.toml OUT --steps 2000\`)."
  echo "LAMMPS: $(lmp -h 2>/dev/null | grep -m1 "Simulator" | sed "s/.*Simulator - //") (Debian package $(dpkg-query -W -f='${Version}' lammps 2>/dev/null || echo "?")). Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%Y-%m-%d)."
  exit "${status:-0}"
} | tee "$out"
