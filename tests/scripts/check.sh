#!/usr/bin/env bash
# A study script edited while it runs: bash reads a script as it goes, so after a long command it
# reads on from its old byte offset, in whatever the file holds by then. studies/paper-cell/
# branches.sh once ran a fragment of its edited self after a 100-minute branch (it truncated a
# committed table); its `esac; exit` now ends it before that. This runs `branches.sh extend` in a
# scratch repository with a stand-in `sim` that edits the script (a line inserted at its top)
# while "the branch" runs, and checks that the script ends cleanly and marks the extension done.
# Without the `exit` it fails: it runs a fragment of the edited text from the old offset ("--set:
# command not found").
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
mkdir -p "$scratch/studies/campaign" "$scratch/studies/paper-cell" "$scratch/runs"
cp "$here/studies/campaign/campaign.sh" "$scratch/studies/campaign/"
cp "$here/studies/paper-cell/branches.sh" "$scratch/studies/paper-cell/"
git -C "$scratch" init -q
cat > "$scratch/sim" <<'SIM'
#!/usr/bin/env bash
# Stand-in for sim: `digest LOG` prints a digest line; a run (--from ...) edits the script that
# called it, as a developer would while a branch runs.
if [ "$1" = digest ]; then echo "0000000000000000  t = 1.000000000 s  step = 1  $2"; exit 0; fi
# In place (the same file, as an editor that rewrites it does; a new file by `mv` would not
# matter: bash keeps reading the old one).
f=studies/paper-cell/branches.sh
text=$(cat "$f")
printf '%s\n%s\n' "# a line added while the branch ran, which moves everything below it ........" "$text" > "$f"
SIM
chmod +x "$scratch/sim"
: > "$scratch/runs/mu-9.mcap"
: > "$scratch/runs/mu-9.done"
cd "$scratch"
if ! out=$(EXTEND_S=5 RUNS=runs SIM="$scratch/sim" THREADS=1 bash studies/paper-cell/branches.sh extend 9 2>&1); then
  echo "tests/scripts/check.sh: branches.sh failed after it was edited while it ran:" >&2
  echo "$out" >&2
  exit 1
fi
[ -e runs/mu-9.extend-5.done ] || { echo "tests/scripts/check.sh: no extension marker; output: $out" >&2; exit 1; }
head -c 16 studies/paper-cell/branches.sh | grep -q '^# a line added' || { echo "tests/scripts/check.sh: the stand-in did not edit the script" >&2; exit 1; }
echo "tests/scripts/check.sh: ok (branches.sh edited while it ran, ended cleanly)"
