#!/usr/bin/env python3
"""The steady window's rule on the sweep cell: each re-run branch analysed at the committed
tables' rule (MSER on the kinetic energy and the contact count) and at analyze's default (also
the elastic energy and the wall power). Checks that the first reproduces the committed row of
results/friction-sweep/sweep.csv, and prints what the default rule changes.

Usage: window_rule.py DIR SWEEP_CSV   (DIR/mu-M/{kinetic-contacts,default}/sweep.csv)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "paper-cell"))
from observables import BAND, num, print_comparison, read_rows, window  # noqa: E402

d, committed_csv = Path(sys.argv[1]), Path(sys.argv[2])
committed = {num(r["mu_p"]): r for r in read_rows(committed_csv)}
print("# The steady window's rule on the sweep cell\n")
print(
    "The branches of `results/friction-sweep/` named below, run again from a fresh preparation of"
    " the `sweep` preset with the same `--set` values (`studies/friction-sweep/window-rule.sh`), and"
    " analysed twice: with `--transient-series kinetic,contacts` (the window's start as the committed"
    " tables have it: the later MSER cut of the kinetic energy and the contact count) and with"
    " analyze's default (the latest cut of those two, the elastic energy and the wall power).\n"
)
for f in sorted(d.glob("mu-*/kinetic-contacts/sweep.csv")):
    old = read_rows(f)[0]
    new = read_rows(f.parent.parent / "default" / "sweep.csv")[0]
    m = num(old["mu_p"])
    print(f"## μ_p = {m:g}\n")
    ref = committed.get(m)
    if ref is None:
        print("No committed row for this μ_p.\n")
    else:
        cols = [c for c, _ in BAND] + [c + "_se" for c, _ in BAND] + ["window_from_s", "window_to_s", "snapshots"]
        cols = [c for c in cols if c in ref and c in old]
        rel = []
        for c in cols:
            a, b = num(ref[c]), num(old[c])
            if a == b or (a != a and b != b):  # equal, or both NaN
                rel.append(0.0)
            else:
                rel.append(abs(b / a - 1) if a else float("inf"))
        worst = max(rel) if rel else float("nan")
        equal = sum(1 for r in rel if r == 0.0)
        print(
            f"Against the committed row of `sweep.csv` ({len(cols)} columns: every band observable, its"
            f" error and the window): {equal} equal to the last digit, the largest relative difference"
            f" {worst:.1e}"
            + (
                ": rounding (in R_c and W also the iterative band fit's stopping point), which"
                " a different trajectory (chaotic: percent-level within a second) could not give. The"
                " same branch, analysed by a later revision of analyze."
                if worst < 1e-6
                else ": not the committed branch."
            )
            + "\n"
        )
    print(f"Windows: committed rule {window(old)}; default rule {window(new)}.\n")
    print_comparison(old, new, "kinetic, contacts", "default rule", "default / committed − 1")
