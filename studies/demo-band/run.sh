#!/usr/bin/env bash
# The demo run end to end and its shear band: runs the default scene (`sim --out`), then
# band.py on the log, and writes results/demo-band.md (times, containment, omega/Omega profile).
# Usage: studies/demo-band/run.sh [extra sim args, e.g. --end 10]     (from the repository root)
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -c "import mcap, mcap_protobuf, numpy" 2>/dev/null || .venv/bin/pip install --quiet mcap==1.6.0 mcap-protobuf-support==0.6.0 numpy
cargo build --release --bin sim
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
./target/release/sim --out "$work/demo.mcap" --quiet "$@"
name=demo-band${1:+-$(echo "$*" | tr -c 'a-zA-Z0-9.' '_' | sed 's/_*$//')}
{
  .venv/bin/python studies/demo-band/band.py "$work/demo.mcap" | sed "s|$work/||"
  echo
  echo "Command: \`studies/demo-band/run.sh $*\` (sim: \`sim --out demo.mcap --quiet $*\`), git $(git rev-parse --short HEAD)."
  echo "Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%Y-%m-%d)."
} | tee "results/$name.md"
