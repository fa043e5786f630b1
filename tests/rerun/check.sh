#!/usr/bin/env bash
# The optional Rerun feature (issue 10): a default build links no rerun crate; with
# `--features rerun`, `analyze rerun` turns a short demo log into a recording, which the official
# Rerun CLI of the same version (PyPI rerun-sdk 0.36.3, in .venv) verifies and whose entity paths
# and row counts check_rrd.py checks. Run by .ci/test after the test suite.
set -euo pipefail
cd "$(dirname "$0")/../.."
if cargo tree -p shearcell-analyze -e normal --locked --prefix none | grep -qE "^(rerun|re_sdk) v"; then
  echo "a default build of shearcell-analyze depends on rerun"; exit 1
fi
.venv/bin/python -c "import rerun" 2>/dev/null || .venv/bin/pip install --quiet --disable-pip-version-check rerun-sdk==0.36.3
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true
cargo clippy -p shearcell-analyze --features rerun --all-targets --locked -- -D warnings
cargo test -p shearcell-analyze --features rerun --lib --locked rerun_view
cargo build --locked --bin sim
cargo build --locked -p shearcell-analyze --features rerun --bin analyze
# Cargo's target directory (CARGO_TARGET_DIR where set, as on a shared build cache).
target=${CARGO_TARGET_DIR:-target}
work=$target/rerun-check
mkdir -p "$work"
"$target/debug/sim" --preset demo --end 0.2 --out "$work/demo.mcap" --force --quiet
"$target/debug/analyze" rerun "$work/demo.mcap" --out "$work/demo.rrd" --snapshots all 2> "$work/analyze.err"
cat "$work/analyze.err"
snapshots=$(sed -n 's/.*(\([0-9]*\) snapshots,.*/\1/p' "$work/analyze.err")
.venv/bin/python tests/rerun/check_rrd.py .venv/bin/rerun "$work/demo.rrd" "$snapshots"
