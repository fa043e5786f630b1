#!/usr/bin/env bash
# Shearing branches of the paper's own cell (`paper` preset: 90°, 37010 particles, f_o = 0.01 1/s)
# from the committed prepared packing results/paper-cell/prepared.mcap, at dt = t_c/20, and the
# time-step check at t_c/50 over one stretch of one of them.
#
# Usage (from the repository root):
#   studies/paper-cell/branches.sh MU [MU ...]   shear each mu_p for SHEAR_S (default 18 s)
#   studies/paper-cell/branches.sh dt-check      mu_p = DT_MU (default 0.1) sheared 18 s at
#                                                  t_c/20 (or the committed state
#                                                  results/paper-cell/mu-0.1-sheared-18s.mcap), then
#                                                  from it DT_STRETCH_S (default 3 s) at t_c/50
#                                                  and at t_c/20 (DT_ONLY=tc50|tc20: one of them)
#   EXTEND_S=S studies/paper-cell/branches.sh extend MU [MU ...]
#                                                continue finished branches to S s of shearing
#   studies/paper-cell/branches.sh analyse       analysis outputs of every finished branch into
#                                                  results/paper-cell/mu-*/ (and of the check's
#                                                  lead-in), the check into dt-check/,
#                                                  side-by-side.md and the paper's figures from
#                                                  those tables into figures/, and for each
#                                                  branch its window's two halves (halves.md)
#
# Every step is idempotent and resumable (studies/campaign/campaign.sh: a `.done` marker per step;
# an interrupted step continues with `sim resume` from its newest checkpoint). Logs in RUNS
# (default runs/paper-cell-branches); THREADS (default all cores).
#
# `split_bottom.shear_time=S` shears a branch for S seconds from the end of the preparation
# (t = 1.3495 s). S = 18 (0.18 turn at f_o = 0.01 1/s; the `sweep` cell's branches run 25 s): the
# mu_p = 0.1 branch is steady from 5.5 s of shearing on (MSER), so 18 s leaves a window of about
# 12 s, 50 snapshots every 0.25 s, and one branch is about 8.9e5 steps at t_c/20: about 48 min on
# the 2 cores here at 2 threads, or 84 min at 1 thread, two branches at once (THREADS=1), when
# nothing else runs.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
# shellcheck source=../campaign/campaign.sh
source studies/campaign/campaign.sh
CAMPAIGN_RUNS=${RUNS:-runs/paper-cell-branches}
SIM=${SIM:-target/release/sim}
ANALYZE=${ANALYZE:-target/debug/analyze}
THREADS=${THREADS:-$(nproc)}
NICE=${NICE:-0}
mkdir -p "$CAMPAIGN_RUNS"
prepared=results/paper-cell/prepared.mcap
shear_s=${SHEAR_S:-18}
dt_mu=${DT_MU:-0.1}
dt_stretch=${DT_STRETCH_S:-3}
dt_split=18 # seconds of shearing before the branch point of the check
out=${OUT:-results/paper-cell}
cadence=(--set output.states_every=0.25 --set output.contacts_every=0.25)

newest() { campaign_newest_with_checkpoint "$1"; }

branch() { # NAME FROM [--set ...]
  local name=$1 from=$2
  shift 2
  campaign_step "$name" --from "$from" "$@"
}

at20_name="mu-$dt_mu.sheared-${dt_split}s"
dt50_name="mu-$dt_mu.stretch-tc50"
dt20_name="mu-$dt_mu.stretch-tc20"
# The committed sheared state (a 0-step `sim resume` of the lead-in's log: its last checkpoint
# only), so that the check need not shear the first 18 s again.
at20_committed=${AT20:-$out/mu-$dt_mu-sheared-${dt_split}s.mcap}
# Shearing starts where the preparation ended; the check's window is the stretch.
prep_t=$("$SIM" digest "$prepared" | awk '{print $4}')
stretch_from=$(python3 -c "print($prep_t + $dt_split)")
stretch_to=$(python3 -c "print($prep_t + $dt_split + $dt_stretch)")

case ${1:-} in
  dt-check)
    # mu_p = DT_MU sheared 18 s at t_c/20 from the committed packing (the same changes as its
    # branch) or, where it is committed, that state; then from that one state DT_STRETCH_S more
    # at t_c/50 and at t_c/20 (2 threads each, one after the other).
    if [ -e "$at20_committed" ] && ! campaign_done "$at20_name"; then
      at20=$at20_committed
    else
      branch "$at20_name" "$prepared" --set contact.mu="$dt_mu" --set time.dt_over_tc=0.05 \
        --set split_bottom.shear_time=$dt_split "${cadence[@]}"
      at20=$(newest "$at20_name")
    fi
    end_shear=$(python3 -c "print($dt_split + $dt_stretch)")
    # DT_ONLY=tc50 or tc20: that stretch only, so that the two can run at once, one per core
    # (THREADS=1 each: two 1-thread runs take the 2 cores better than one 2-thread run, 1.76x).
    case ${DT_ONLY:-both} in
      tc50 | both) branch "$dt50_name" "$at20" --set time.dt_over_tc=0.02 --set split_bottom.shear_time="$end_shear" ;;
    esac
    case ${DT_ONLY:-both} in
      tc20 | both) branch "$dt20_name" "$at20" --set split_bottom.shear_time="$end_shear" ;;
      tc50) ;;
      *) echo "DT_ONLY must be tc50, tc20 or both, not '$DT_ONLY'" >&2; exit 2 ;;
    esac
    ;;
  analyse)
    # Each finished branch: fields (with the PDFs) and a one-row sweep table over its MSER window,
    # and the scene and git revision of its logs, in $out/mu-M/; then the dt check over the
    # common stretch, and the side-by-side table against the sweep cell.
    analyse_one() { # DIR LOG... (ANALYZE_WINDOW: extra options)
      local dir=$1 l
      shift
      mkdir -p "$dir"
      local err
      err=$(mktemp)
      # shellcheck disable=SC2086
      "$ANALYZE" fields "$@" --pdf --out "$dir" ${ANALYZE_WINDOW:-} > /dev/null 2> "$err" || { cat "$err" >&2; exit 1; }
      # shellcheck disable=SC2086
      "$ANALYZE" sweep "$@" --out "$dir/sweep" ${ANALYZE_WINDOW:-} > /dev/null 2> "$err" || { cat "$err" >&2; exit 1; }
      rm -f "$err"
      : > "$dir/info.txt"
      for l in "$@"; do "$ANALYZE" info "$l" >> "$dir/info.txt"; done
      find "$dir" -name '*.parquet' -delete
      campaign_log "analysed $* -> $dir"
    }
    # The halves of a branch's window (window_halves.py): is the window long enough?
    analyse_halves() { # DIR LOG...
      local dir=$1 from mid to half which t0 t1
      shift
      read -r from mid to < <(python3 -c "import csv; r = next(csv.DictReader(open('$dir/sweep/sweep.csv'))); \
a, b = r['window_from_s'], r['window_to_s']; print(a, (float(a) + float(b)) / 2, b)")
      for half in "first $from $mid" "second $mid $to"; do
        read -r which t0 t1 <<< "$half"
        ANALYZE_WINDOW="--from-time $t0 --to-time $t1" analyse_one "$dir/halves/$which" "$@"
        rm -f "$dir/halves/$which/pdf.csv" "$dir/halves/$which/info.txt"
      done
      python3 studies/paper-cell/window_halves.py "$dir" > "$dir/halves.md"
    }
    for done_marker in "$CAMPAIGN_RUNS"/mu-*.done; do
      [ -e "$done_marker" ] || continue
      name=$(basename "$done_marker" .done)
      case $name in
        "$at20_name")
          # The dt check's lead-in: a branch of DT_MU as far as its first 18 s (a preliminary
          # look at that branch; its own folder).
          # shellcheck disable=SC2046
          analyse_one "$out/$name" $(campaign_logs "$name")
          ;;
        mu-*.stretch-*) ;; # the dt check's stretches: analysed over their common window below
        *)
          # shellcheck disable=SC2046
          analyse_one "$out/$name" $(campaign_logs "$name")
          # shellcheck disable=SC2046
          analyse_halves "$out/$name" $(campaign_logs "$name")
          # The row at the window rule of the sweep cell's committed tables (MSER on the kinetic
          # energy and the contact count only), for side-by-side.md.
          # shellcheck disable=SC2046
          "$ANALYZE" sweep $(campaign_logs "$name") --transient-series kinetic,contacts \
            --out "$out/$name/sweep-kinetic-contacts" > /dev/null
          rm -f "$out/$name/sweep-kinetic-contacts/sweep.parquet"
          ;;
      esac
    done
    if campaign_done "$dt20_name" && campaign_done "$dt50_name"; then
      export ANALYZE_WINDOW="--from-time $stretch_from --to-time $stretch_to"
      # shellcheck disable=SC2046
      analyse_one "$out/dt-check/tc-20" $(campaign_logs "$dt20_name")
      # shellcheck disable=SC2046
      analyse_one "$out/dt-check/tc-50" $(campaign_logs "$dt50_name")
      unset ANALYZE_WINDOW
      python3 studies/paper-cell/dt_check.py "$out/dt-check" > "$out/dt-check/README.md"
    fi
    python3 studies/paper-cell/side_by_side.py "$out" results/friction-sweep > "$out/side-by-side.md"
    # The paper's figures from the branches' tables (no logs needed): one folder per mu_p, the
    # lead-in's where its mu_p has no branch folder of its own.
    dirs=()
    for d in "$out"/mu-*/; do
      d=${d%/}
      [ -e "$d/sweep/sweep.csv" ] && [ -e "$d/pdf.csv" ] || continue
      case $(basename "$d") in
        *.stretch-*) continue ;;
        *.sheared-*) [ -d "${d%.sheared-*}" ] && continue ;;
      esac
      dirs+=("$d")
    done
    if [ ${#dirs[@]} -gt 0 ]; then
      rm -rf "$out/figures"
      "$ANALYZE" figures --tables "${dirs[@]}" --out "$out/figures" > /dev/null
      campaign_log "figures of ${dirs[*]} -> $out/figures"
    fi
    ;;
  extend)
    # EXTEND_S (seconds of shearing in all) for each finished branch named: a further part log
    # (mu-M.partK.mcap) from its newest checkpoint; `analyse` joins the parts.
    shift
    : "${EXTEND_S:?extend needs EXTEND_S, the new shearing time of the branches in seconds}"
    for mu in "$@"; do
      name=mu-$mu
      base=$CAMPAIGN_RUNS/$name
      campaign_done "$name" || { echo "branches.sh: $name has not finished; run it first" >&2; exit 2; }
      [ -e "$base.extend-$EXTEND_S.done" ] && continue
      last=$(newest "$name")
      k=$(campaign_logs "$name" | sed -n 's/.*\.part\([0-9]*\)\.mcap$/\1/p' | sort -n | tail -1)
      part="$base.part$((${k:-0} + 1)).mcap"
      t0=$(date +%s)
      campaign_log "$name: extend $last to $EXTEND_S s of shearing -> $part"
      nice -n "$NICE" "$SIM" --from "$last" --set split_bottom.shear_time="$EXTEND_S" --out "$part" \
        --threads "$THREADS" --quiet
      touch "$base.extend-$EXTEND_S.done"
      campaign_log "$name extended in $(($(date +%s) - t0)) s"
    done
    ;;
  '' | -h | --help)
    sed -n '2,31p' "$0"
    exit 2
    ;;
  *)
    for mu in "$@"; do
      branch "mu-$mu" "$prepared" --set contact.mu="$mu" --set time.dt_over_tc=0.05 \
        --set split_bottom.shear_time="$shear_s" "${cadence[@]}"
    done
    ;;
# `exit` on the line of `esac`: bash parses the line whole before it runs it, so it never reads
# past the case statement, and an edit of this file while a branch runs (bash reads a script
# as it goes) cannot run the rest of the edited file from the old offset.
esac; exit
