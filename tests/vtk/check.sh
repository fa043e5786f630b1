#!/usr/bin/env bash
# `analyze vtk` (issue 33) read back by a real reader: a short run of the tiny split-bottom
# scene, its VTK files, and a CSV export of one snapshot of each channel, which
# check_vtk.py compares with what meshio (PyPI meshio 5.3.5, in .venv) reads from the files.
# Where ParaView's pvpython is installed, VTK's own XML readers read every file too
# (read_with_vtk.py; skipped otherwise). Run by .ci/test after the test suite.
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! .venv/bin/python -c "import meshio, mcap, mcap_protobuf" 2>/dev/null; then
  echo "tests/vtk/check.sh: meshio (or the MCAP reader) is missing from .venv:" >&2
  echo "  .venv/bin/pip install meshio==5.3.5 mcap==1.6.0 mcap-protobuf-support==0.6.0   (bash .ci/test does this)" >&2
  exit 1
fi
cargo build --locked --bin sim --bin analyze
# Cargo's target directory (CARGO_TARGET_DIR where set, as on a shared build cache).
target=${CARGO_TARGET_DIR:-target}
work=$target/vtk-check
rm -rf "$work"
mkdir -p "$work"
"$target/debug/sim" --scene tests/data/scenes/tiny-split-bottom.toml --out "$work/tiny.mcap" --force --quiet
"$target/debug/analyze" vtk "$work/tiny.mcap" --out "$work/vtk" 2> "$work/analyze.err"
cat "$work/analyze.err"
shear=yes
if grep -q "shear_rate_per_s left out" "$work/analyze.err"; then shear=no; fi
# The last contact snapshot and the particle snapshot of the same time (the tiny scene writes
# states every 0.01 s and contacts every 0.02 s).
t=$(sed -n 's/.*timestep="\([^"]*\)".*/\1/p' "$work/vtk/contacts.pvd" | tail -1)
"$target/debug/analyze" export "$work/tiny.mcap" --what particles --snapshots "$t:$t" --out "$work/particles.csv"
"$target/debug/analyze" export "$work/tiny.mcap" --what contacts --snapshots "$t:$t" --out "$work/contacts.csv"
.venv/bin/python tests/vtk/check_vtk.py "$work/vtk" "$work/particles.csv" "$work/contacts.csv" "$work/tiny.mcap" \
  --shear-rate "$shear"
if command -v pvpython >/dev/null 2>&1; then
  pvpython tests/vtk/read_with_vtk.py "$work/vtk"
else
  echo "tests/vtk/check.sh: no pvpython (ParaView) here; VTK's own readers not tried"
fi
