#!/usr/bin/env python3
"""Whether a branch's steady window is long enough: its band observables over the first and the
second half of the window (the MSER window of the whole branch, split at its middle), side by
side. A window that is steady and long enough gives halves that agree within their block errors;
a drift shows as the same sign across the quantities and |Δ/σ| beyond 2.

Usage: window_halves.py DIR   (DIR/halves/first/ and DIR/halves/second/, each with fields.csv and
                                sweep/sweep.csv; DIR/sweep/sweep.csv the whole window's row)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from observables import print_common_bins, print_comparison, read_fields, read_rows, window  # noqa: E402

d = Path(sys.argv[1])
whole = read_rows(d / "sweep" / "sweep.csv")[0]
halves = {k: read_rows(d / "halves" / k / "sweep" / "sweep.csv")[0] for k in ("first", "second")}
print(f"# {d.name}: the first and the second half of the steady window\n")
print(
    f"μ_p = {whole['mu_p']}; the whole window {window(whole)}; first half {window(halves['first'])};"
    f" second half {window(halves['second'])}. Each half is analysed on its own (its own band fit"
    " and 5 blocks); Δ/σ is the difference over the two block errors combined.\n"
)
print_comparison(halves["first"], halves["second"], "first half", "second half", "second / first − 1")
print_common_bins(
    read_fields(d / "halves" / "second"), read_fields(d / "halves" / "first"), "second", "first", "in both halves"
)
print("Command: `studies/paper-cell/branches.sh analyse` (`analyze fields` and `analyze sweep` with")
print("`--from-time` and `--to-time` at the halves of the whole window).")
