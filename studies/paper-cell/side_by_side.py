#!/usr/bin/env python3
"""The paper cell against the reduced `sweep` cell at the paper's rate: every band observable for
the μ_p both have, with block errors and the difference in units of the combined error.

Usage: side_by_side.py PAPER_DIR SWEEP_DIR   (PAPER_DIR/mu-M/sweep/sweep.csv, SWEEP_DIR/sweep.csv)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from observables import num, print_comparison, print_overview, print_values, read_rows, window  # noqa: E402

paper_dir, sweep_dir = Path(sys.argv[1]), Path(sys.argv[2])
sweep = {num(r["mu_p"]): r for r in read_rows(sweep_dir / "sweep.csv")}
# The sweep cell's branches run again and analysed at the default window rule as well
# (studies/friction-sweep/window-rule.sh), by μ_p: (row, folder).
sweep_again = {}
for f in (sweep_dir / "window-rule").glob("mu-*/default/sweep.csv"):
    r = read_rows(f)[0]
    sweep_again[num(r["mu_p"])] = (r, f.parent.parent)
paper = {}  # at the sweep cell's window rule, for the comparison
paper_now = {}  # at analyze's default window rule
# The branches (mu-M/); the dt check's lead-in (mu-M.sheared-18s/) is the branch of its mu_p (the
# same --set values as `branches.sh M` with the default 18 s), used where mu-M/ has not run.
# The sweep cell's tables were made when the window's start was the MSER cut of the kinetic
# energy and the contact count alone: each branch's row at that rule is in
# mu-M/sweep-kinetic-contacts/ (the lead-in's analysis predates the stress series, so its own row
# is at that rule).
lead_in = set()
for f in sorted(paper_dir.glob("mu-*/sweep/sweep.csv"), key=lambda p: ".sheared-" in str(p), reverse=True):
    r = read_rows(f)[0]
    m = num(r["mu_p"])
    kc = f.parent.parent / "sweep-kinetic-contacts" / "sweep.csv"
    paper_now[m] = r
    paper[m] = read_rows(kc)[0] if kc.exists() else r
    if ".sheared-" in str(f):
        lead_in.add(m)
    else:
        lead_in.discard(m)
mus = sorted(m for m in paper if m in sweep)

print("# The paper cell against the sweep cell, band observables\n")
print(
    "Paper cell: the `paper` preset (90°, 37010 particles, R_s = 85 mm), branches from"
    " `results/paper-cell/prepared.mcap` at dt = t_c/20, f_o = 0.01 1/s (`results/paper-cell/mu-*/`)."
    " Sweep cell: the `sweep` preset (60°, 2938 particles, geometry halved) at the same rate and"
    " t_c/50 (`results/friction-sweep/`). Both over their MSER windows with the default bins (two"
    " mean diameters) and band criterion. Each cell: value ± block error; Δ/σ = (paper − sweep) over"
    " the two errors combined. Both windows start at the latest MSER cut of the kinetic energy and"
    " the contact count (the rule of the sweep cell's tables); the paper cell's values at analyze's"
    " default rule, which also waits for the elastic energy and the wall power, are in the second"
    " table and in `mu-*/sweep/`.\n"
)
if not mus:
    print("No μ_p has both a paper-cell branch and a sweep-cell branch yet.")
    sys.exit(0)
names = {m: f"μ_p = {m:g}" + (" (lead-in)" if m in lead_in else "") for m in mus}
print("## Overview: paper / sweep − 1 (Δ/σ) for each μ_p\n")
print_overview({m: (sweep[m], paper[m]) for m in mus}, names)
print("## The paper cell over μ_p at the default window rule: value ± block error\n")
print(
    "The window starts at the latest MSER cut of the kinetic energy, the contact count, the elastic"
    " energy and the wall power (`analyze`'s default; the lead-in's at the first two only).\n"
)
print("Windows: " + "; ".join(f"μ_p = {m:g} {window(paper_now[m])}" for m in sorted(paper_now)) + ".\n")
print_values(paper_now, {m: names.get(m, f"μ_p = {m:g}") for m in paper_now})
for m in mus:
    p, s = paper[m], sweep[m]
    print(f"## μ_p = {m:g}\n")
    if m in lead_in:
        print(
            "The paper cell's branch here is the dt check's lead-in (`mu-%g.sheared-18s/`): the same"
            " settings as `branches.sh %g`, sheared 18 s.\n" % (m, m)
        )
    print(f"Windows: paper {window(p)}; sweep {window(s)}.\n")
    print_comparison(s, p, "sweep cell", "paper cell", "paper / sweep − 1")
    if m in sweep_again and m not in lead_in:
        (s2, again), p2 = sweep_again[m], paper_now[m]
        print(
            f"At the default window rule on both sides (the sweep cell's branch run again,"
            f" `{again.relative_to(sweep_dir.parent.parent)}`): windows paper {window(p2)};"
            f" sweep {window(s2)}.\n"
        )
        print_comparison(s2, p2, "sweep cell", "paper cell", "paper / sweep − 1")
print(
    "Lengths (R_c, W) scale with the cell: the paper cell is twice the sweep cell's size. The paper"
    " cell's branches are sheared 18 s, the sweep cell's 25 s; both windows are steady (MSER).\n"
)
print("Command: `studies/paper-cell/branches.sh analyse`.")
