#!/usr/bin/env python3
"""The sweep cell in a 90° sector against the same cell in its 60° sector: every band observable
for the μ_p both have, with block errors and the difference in units of the combined error.

Usage: compare.py SECTOR_DIR SWEEP_DIR   (SECTOR_DIR/mu-M/sweep-kinetic-contacts/sweep.csv,
                                         SWEEP_DIR/sweep.csv)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "paper-cell"))
from observables import num, print_comparison, read_rows, window  # noqa: E402

wide_dir, sweep_dir = Path(sys.argv[1]), Path(sys.argv[2])
sweep = {num(r["mu_p"]): r for r in read_rows(sweep_dir / "sweep.csv")}
wide = {}
# The 60° tables were made when the window's start was the MSER cut of the kinetic energy and
# the contact count alone: the 90° rows at that rule (mu-M/sweep-kinetic-contacts/).
for f in sorted(wide_dir.glob("mu-*/sweep-kinetic-contacts/sweep.csv")):
    r = read_rows(f)[0]
    wide[num(r["mu_p"])] = r
mus = sorted(m for m in wide if m in sweep)

print("# The sector: the sweep cell at 90° against 60°, band observables\n")
print(
    "60°: the `sweep` preset (2938 particles), its branches at f_o = 0.01 1/s, 25 s, t_c/50"
    " (`results/friction-sweep/`). 90°: the same cell opened to the paper's sector with 1.5 times"
    " the particles (`studies/sector/sweep-90.toml`, 4407 particles), its own preparation, the same"
    " branch settings (`results/sector/mu-*/`). Both over their MSER windows (the latest cut of the"
    " kinetic energy and the contact count, the rule of the 60° tables; the 90° rows at analyze's"
    " default rule, which also waits for the stresses, are in `results/sector/mu-*/sweep/`) with"
    " the default bins and band criterion. Each cell: value ± block error; Δ/σ = (90° − 60°) over the two errors"
    " combined. The two are different packings: part of any difference is the spread between"
    " preparations, not the sector.\n"
)
if not mus:
    print("No μ_p has both a 90° branch and a 60° branch yet.")
    sys.exit(0)
for m in mus:
    w, s = wide[m], sweep[m]
    print(f"## μ_p = {m:g}\n")
    print(f"Windows: 60° {window(s)}; 90° {window(w)}.\n")
    print_comparison(s, w, "60°", "90°", "90° / 60° − 1")
print("Command: `THREADS=1 studies/campaign/local.sh studies/sector/campaign.sh`.")
