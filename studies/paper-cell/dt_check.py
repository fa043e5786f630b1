#!/usr/bin/env python3
"""The time-step check on the paper cell: the same stretch of shearing from one sheared state at
t_c/20 (the branches' dt) and at t_c/50 (the paper's), band observables side by side.

Usage: dt_check.py DIR   (DIR holds tc-20/ and tc-50/, each with sweep/sweep.csv and info.txt)
"""
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from observables import BAND, fmt, print_common_bins, read_fields, read_rows, value_se, z_score  # noqa: E402

d = Path(sys.argv[1])
rows = {k: read_rows(d / k / "sweep" / "sweep.csv")[0] for k in ("tc-20", "tc-50")}
info = {k: (d / k / "info.txt").read_text() for k in rows}


def line(text, key):
    return next((ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith(key)), "?")


print("# The time step on the paper cell: t_c/20 against t_c/50 over one stretch\n")
r20, r50 = rows["tc-20"], rows["tc-50"]
print(
    f"One sheared state (μ_p = {r20['mu_p']}, the `paper` preset sheared 18 s at t_c/20 from the committed packing,"
    f" `results/paper-cell/mu-0.1-sheared-18s.mcap`, t = {float(r20['window_from_s']):.2f} s), continued for the same stretch at t_c/20 and at t_c/50"
    f" (`sim --from ... --set time.dt_over_tc=0.02`); both analysed over the window"
    f" {float(r20['window_from_s']):.2f} s .. {float(r20['window_to_s']):.2f} s"
    f" ({int(float(r20['snapshots']))} and {int(float(r50['snapshots']))} snapshots, 5 blocks). The two continuations start from the"
    " same bits, but a granular packing is chaotic: they decorrelate within a fraction of a second, so"
    " their difference is a systematic one of dt plus the statistical error of two short windows,"
    " which the Δ/σ column (σ the two block errors combined) measures.\n"
)
print("| quantity | t_c/20 | t_c/50 | Δ (t_c/20 − t_c/50) | Δ/σ |")
print("| --- | --- | --- | --- | --- |")
worst = []
for col, label in BAND:
    a, sa = value_se(r50, col)
    b, sb = value_se(r20, col)
    if not (math.isfinite(a) and math.isfinite(b)):
        continue
    z = z_score(a, sa, b, sb)
    rel = (b - a) / a if a else math.nan
    worst.append((abs(z), label, rel, z))
    print(f"| {label} | {fmt(b, sb)} | {fmt(a, sa)} | {rel:+.2%} | {z:+.1f} |")
print()
worst.sort(reverse=True)
big = [w for w in worst if w[0] > 2]
print(
    f"Largest |Δ/σ|: {worst[0][1]} ({worst[0][2]:+.2%}, {worst[0][3]:+.1f}σ); "
    f"{len(big)} of {len(worst)} quantities beyond 2σ.\n"
)
# The band averages above are over each run's own band bins, which the band fit chooses from
# its own window: where the two choices differ, the averages differ by the depth of the bins
# that one of them has and the other has not. The same averages over the bins that are band
# bins at both time steps separate that from dt.
print_common_bins(read_fields(d / "tc-20"), read_fields(d / "tc-50"), "t_c/20", "t_c/50", "at both time steps")
for k, r in rows.items():
    print(
        f"- {k}: dt = {float(r['dt_s']):.4e} s, energy-audit residual {float(r['energy_residual_rel']):.2e} of the"
        f" energy that flowed, {float(r['sim_wall_s']):.0f} s of simulation wall time for the log(s)"
        f" ({line(info[k], 'ended')})"
    )
print()
print("Command: `studies/paper-cell/branches.sh dt-check`, then `studies/paper-cell/branches.sh analyse`.")
