#!/usr/bin/env bash
# The optional Rerun feature (issue 10): a default build links no rerun crate; with
# `--features rerun`, `analyze rerun` turns a short demo log into a recording, which the official
# Rerun CLI of the same version (PyPI rerun-sdk 0.36.3, in .venv) verifies and whose entity paths
# and row counts check_rrd.py checks; then the Rerun viewer of that version renders the recording
# headless through Mesa's software Vulkan (lavapipe, Debian's mesa-vulkan-drivers, installed here
# with apt-get where it is missing) and check_shot.py checks that the screenshot's 3D view shows
# particles coloured by omega/Omega (about 5 s; the install, where needed, about 30 s). Run by
# .ci/test after the test suite.
set -euo pipefail
cd "$(dirname "$0")/../.."
if cargo tree -p shearcell-analyze -e normal --locked --prefix none | grep -qE "^(rerun|re_sdk) v"; then
  echo "a default build of shearcell-analyze depends on rerun"; exit 1
fi
.venv/bin/python -c "import rerun, PIL" 2>/dev/null || .venv/bin/pip install --quiet --disable-pip-version-check rerun-sdk==0.36.3 pillow==13.0.0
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

# A headless screenshot: the viewer needs a Vulkan driver; without a GPU that is lavapipe.
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  echo "== no lavapipe Vulkan driver (/usr/share/vulkan/icd.d/lvp_icd*.json): installing mesa-vulkan-drivers"
  if [ "$(id -u)" = 0 ]; then sudo=""; elif sudo -n true 2>/dev/null; then sudo="sudo -n"; else
    echo "cannot render the recording: mesa-vulkan-drivers is missing and apt-get needs root (no root, no passwordless sudo)"; exit 1
  fi
  if ! command -v apt-get >/dev/null; then
    echo "cannot render the recording: mesa-vulkan-drivers is missing and there is no apt-get to install it"; exit 1
  fi
  if ! { timeout 180 $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive timeout 180 $sudo apt-get install -y -qq mesa-vulkan-drivers; } > "$work/apt.log" 2>&1; then
    tail -20 "$work/apt.log"
    echo "cannot render the recording: installing mesa-vulkan-drivers failed (above; full log $work/apt.log)"; exit 1
  fi
fi
# A port of its own, so that a viewer already running on the default port is not taken for it.
port=$(.venv/bin/python -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
rm -f "$work/demo.png"
if ! RUST_LOG=error timeout 120 .venv/bin/rerun --headless --bind 127.0.0.1 --port "$port" --window-size 1500x900 \
    --screenshot-to "$work/demo.png" "$work/demo.rrd" > "$work/viewer.log" 2>&1 || [ ! -s "$work/demo.png" ]; then
  tail -20 "$work/viewer.log"
  echo "the headless Rerun viewer made no screenshot of $work/demo.rrd (log above: $work/viewer.log)"; exit 1
fi
.venv/bin/python tests/rerun/check_shot.py "$work/demo.png"
