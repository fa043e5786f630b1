#!/usr/bin/env bash
# Peak memory and throughput of `analyze fields --pdf` against the number of snapshots averaged:
# the same log with growing windows (--from-time), each run under /usr/bin/time -v.
# Usage: studies/analyze-memory/run.sh LOG [LOG...]    (from the repository root; the logs of
# one run, e.g. runs/friction-sweep/mu-0.1.mcap). Writes results/analyze-memory.md.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
cargo build --bin analyze
bin=./target/debug/analyze
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
# Shear start and last snapshot time from a first full analysis.
$bin fields "$@" --out "$work/full" 2> "$work/full.err"
start=$(sed -n 's/^shear started at: \(.*\) s$/\1/p' "$work/full/fields.txt")
last=$(sed -n 's/^window: .* \.\. \(.*\) s, .*/\1/p' "$work/full/fields.txt")
{
  echo "# analyze: peak memory against the number of snapshots"
  echo
  echo "Logs: \`$*\` ($(du -ch "$@" | tail -1 | cut -f1) on disk). Binary: dev profile with the analysis crate at opt-level 3 (as the tests build it)."
  echo "Each row: \`analyze fields LOGS --pdf --from-time T\` (three passes over the window: index, fields, PDFs), peak resident memory from /usr/bin/time -v."
  echo
  echo "| window start [s] | snapshots | contacts read | wall [s] | contacts/s | peak RSS [MiB] |"
  echo "| --- | --- | --- | --- | --- | --- |"
  for frac in 0.9 0.75 0.5 0.25 0.0; do
    t=$(python3 -c "print($start + $frac * ($last - $start))")
    /usr/bin/time -v $bin fields "$@" --pdf --from-time "$t" --out "$work/o" 2> "$work/err" > /dev/null
    snaps=$(sed -n 's/^window: .* s, \([0-9]*\) snapshots.*/\1/p' "$work/o/fields.txt")
    contacts=$(sed -n 's/^contacts read: //p' "$work/o/fields.txt")
    wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$work/err" | awk -F: '{print ($1 * 60 + $2)}')
    rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/err")
    echo "| $t | $snaps | $contacts | $wall | $(python3 -c "print(f'{$contacts / $wall:.3g}')") | $(python3 -c "print(f'{$rss / 1024:.1f}')") |"
  done
  echo
  echo "contacts/s counts each contact once (the fields pass); the PDF pass reads the window again."
  echo "Command: \`studies/analyze-memory/run.sh $*\`, git $(git rev-parse --short HEAD)."
  echo "Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%Y-%m-%d)."
} | tee "results/analyze-memory.md"
