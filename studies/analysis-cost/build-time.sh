#!/usr/bin/env bash
# Cold build time of `analyze`: one profile at a time into an empty target folder, with
# `cargo build --timings` (per-crate times in TARGET/cargo-timings/) and /usr/bin/time (wall
# seconds, CPU seconds, peak memory of the largest compiler process).
#
# Usage (from the repository root): studies/analysis-cost/build-time.sh PROFILE TARGET [JOBS]
#   PROFILE  dev | release
#   TARGET   an empty (or missing) target folder, e.g. /tmp/bt-dev
#   JOBS     cargo's -j (default: all cores)
# Prints one line: `PROFILE jobs=J wall_s=W cpu_s=C max_rss_kb=M rev=R`, and the 12 slowest
# units from the timings report.
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
profile=${1:?dev or release} target=${2:?target folder} jobs=${3:-$(nproc)}
if [ -e "$target" ] && [ -n "$(ls -A "$target")" ]; then
  echo "$target is not empty: a cold build needs an empty target folder" >&2
  exit 2
fi
flag=(); [ "$profile" = release ] && flag=(--release)
export CARGO_INCREMENTAL=0 # as .ci/run
log=$(mktemp)
/usr/bin/time -f "%e %U %S %M" -o "$log.time" \
  cargo build --locked "${flag[@]}" -p shearcell-analyze --bin analyze -j "$jobs" --timings \
  --target-dir "$target" > "$log" 2>&1 || { cat "$log" >&2; exit 1; }
read -r wall user sys rss < "$log.time"
cpu=$(python3 -c "print(round($user + $sys, 1))")
echo "$profile jobs=$jobs wall_s=$wall cpu_s=$cpu max_rss_kb=$rss rev=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- Cargo.toml || echo +Cargo.toml)"
# The slowest units: the timings report's unit data (name, version, target, duration in seconds).
html=$(ls -t "$target"/cargo-timings/cargo-timing-*.html | head -1)
python3 - "$html" <<'PY'
import json, re, sys
text = open(sys.argv[1]).read()
m = re.search(r"const UNIT_DATA = (\[.*?\]);", text, re.S)
units = json.loads(m.group(1)) if m else []
units.sort(key=lambda u: -u["duration"])
polars = sum(u["duration"] for u in units if u["name"].startswith("polars"))
total = sum(u["duration"] for u in units)
print(f"units {len(units)}, sum of unit times {total:.0f} s, of which polars-* {polars:.0f} s")
for u in units[:12]:
    print(f"  {u['duration']:7.1f} s  {u['name']} {u['version']} {u.get('target', '')}")
PY
rm -f "$log" "$log.time"
