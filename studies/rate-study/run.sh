#!/usr/bin/env bash
# The rate study in the `sweep` cell: is the reduced sweep quasi-static?
#
# One preparation of the `sweep` preset (as studies/friction-sweep/run.sh makes it), then
# shearing branches at mu_p x f_o, each sheared to the same strain, a quarter turn of the outer
# part (shear_time = 0.25 / f_o: 4 s at 0.0625 1/s, 10 s at 0.025, 25 s at 0.01, the paper's
# rate). Every branch is analysed with the same options (`analyze fields --pdf` and a one-row
# `analyze sweep`), and its outputs are written to results/rate-study/runs/mu-M_fo-F/ with the
# log's scene and git revision (`analyze info`), so that studies/rate-study/table.py rebuilds
# the rate table and its figure from what is committed, without the logs.
#
# The analysis runs once the branches are done (or with SKIP_SIM=1 on those finished so far).
# Resumable: a branch whose log exists without its `.done` marker was interrupted and is
# continued with `sim resume` (a further part log); finished branches are kept. The branches run
# in the order of RUNS_LIST, the most telling first (mu_p = 0 and 0.01 at the paper's rate).
#
# Usage (from the repository root):
#   studies/rate-study/run.sh                       # every branch of the grid, then the table
#   JOBS=2 NICE=19 studies/rate-study/run.sh        # two branches at once, one thread each
#   RUNS_LIST="0:0.01 0.01:0.01" studies/rate-study/run.sh   # a subset, as mu:f_o pairs
#   SKIP_SIM=1 studies/rate-study/run.sh            # analysis of the logs there, then the table
#   RUNS_LIST="... 0.005:0.0625 ..." ANALYSE_LIST="0:0.01 ..." studies/rate-study/run.sh
#                                                   # more branches run than analysed here (the
#                                                   # rest of the 0.0625 sweep, analysed by
#                                                   # studies/friction-sweep/run.sh)
# Environment: RUNS (log folder, default runs/rate-study), JOBS (branches at once, default 1),
# THREADS (threads per branch, default all cores / JOBS), NICE (default 0), OUT (default
# results/rate-study).
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
runs=${RUNS:-runs/rate-study}
out=${OUT:-results/rate-study}
list=${RUNS_LIST:-"0:0.01 0.01:0.01 0:0.025 0.01:0.025 0:0.0625 0.01:0.0625 0.1:0.0625 1.0:0.0625 0.1:0.025 1.0:0.025 0.1:0.01 1.0:0.01"}
jobs=${JOBS:-1}
threads=${THREADS:-$(( $(nproc) / jobs > 0 ? $(nproc) / jobs : 1 ))}
nice_level=${NICE:-0}
mkdir -p "$runs" "$out/runs"
log() { echo "[$(date -u +%Y-%m-%dT%H:%M:%S)] $*" | tee -a "$runs/timings.log"; }
sim() { nice -n "$nice_level" ./target/release/sim --threads "$threads" --quiet "$@"; }
analyze() { nice -n "$nice_level" ./target/debug/analyze "$@"; }
shear_s() { python3 -c "print(round(0.25 / $1, 9))"; }

analyse_branch() {
  local name=$1 dir="$out/runs/$1" logs
  logs=$(ls "$runs/$name".mcap "$runs/$name".part*.mcap 2>/dev/null | sort -V || true)
  mkdir -p "$dir"
  # shellcheck disable=SC2086
  analyze fields $logs --pdf --out "$dir" 2> /dev/null > /dev/null
  # shellcheck disable=SC2086
  analyze sweep $logs --out "$dir/sweep" > /dev/null
  : > "$dir/info.txt"
  for l in $logs; do analyze info "$l" >> "$dir/info.txt"; done
  log "$name analysed -> $dir"
}

if [ -z "${SKIP_SIM:-}" ]; then
  cargo build --release --bin sim
  if [ ! -e "$runs/prepared.done" ]; then
    rm -f "$runs/prepared.mcap"
    log "prepare: sim --preset sweep --prepare-only"
    t0=$(date +%s)
    sim --preset sweep --prepare-only --out "$runs/prepared.mcap"
    touch "$runs/prepared.done"
    log "prepare done in $(( $(date +%s) - t0 )) s"
  fi
  branch() {
    local mu=${1%%:*} fo=${1##*:} name base t0 last k s
    name="mu-${mu}_fo-${fo}"
    base="$runs/$name"
    s=$(shear_s "$fo")
    t0=$(date +%s)
    if [ -e "$base.mcap" ]; then
      last=$(ls "$base".mcap "$base".part*.mcap 2>/dev/null | sort -V | tail -1 || true)
      k=$(ls "$base".part*.mcap 2>/dev/null | wc -l || true)
      log "$name: resume $last -> $base.part$((k + 1)).mcap"
      sim resume "$last" --out "$base.part$((k + 1)).mcap"
    else
      log "$name: branch, f_o = $fo 1/s, $s s of shearing ($threads threads, $(./target/release/sim --version))"
      sim --from "$runs/prepared.mcap" --set contact.mu="$mu" --set split_bottom.rotation_hz="$fo" \
        --set split_bottom.shear_time="$s" --out "$base.mcap"
    fi
    touch "$base.done"
    log "$name done in $(( $(date +%s) - t0 )) s"
  }
  running=0
  for pair in $list; do
    [ -e "$runs/mu-${pair%%:*}_fo-${pair##*:}.done" ] && continue
    # A log that another process has open is a branch being run by another invocation.
    if fuser -s "$runs/mu-${pair%%:*}_fo-${pair##*:}.mcap" 2> /dev/null; then
      log "mu-${pair%%:*}_fo-${pair##*:}: its log is open in another process; left to it"
      continue
    fi
    if [ "$running" -ge "$jobs" ]; then
      wait -n
      running=$((running - 1))
    fi
    branch "$pair" &
    running=$((running + 1))
  done
  while [ "$running" -gt 0 ]; do
    wait -n
    running=$((running - 1))
  done
fi
# Analysis of every finished branch of the list (the analysis is built only now, so that the
# branches start at once).
cargo build --bin analyze
for pair in ${ANALYSE_LIST:-$list}; do
  name="mu-${pair%%:*}_fo-${pair##*:}"
  if [ -e "$runs/$name.done" ]; then analyse_branch "$name"; fi
done
cp "$runs/timings.log" "$out/timings.log"
# The table and figure: polars and matplotlib in a virtual environment of their own.
if [ ! -x runs/venv/bin/python ]; then
  python3 -m venv runs/venv
  runs/venv/bin/pip install --quiet --disable-pip-version-check polars matplotlib
fi
runs/venv/bin/python studies/rate-study/table.py "$out"
