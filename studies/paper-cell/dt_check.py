#!/usr/bin/env python3
"""The time-step check on the paper cell: the same stretch of shearing from one sheared state at
t_c/20 (the branches' dt) and at t_c/50 (the paper's), band observables side by side.

Usage: dt_check.py DIR   (DIR holds tc-20/ and tc-50/, each with sweep/sweep.csv and info.txt)
"""
import csv
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from observables import BAND, fmt, read_rows, value_se, z_score  # noqa: E402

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
fields = {k: {(r["bin_r"], r["bin_z"]): r for r in csv.DictReader(open(d / k / "fields.csv"))} for k in rows}


def in_band(r):
    return float(r["in_band"]) > 0.5


f20, f50 = fields["tc-20"], fields["tc-50"]
common = sorted(k for k, r in f20.items() if in_band(r) and k in f50 and in_band(f50[k]))
only = {name: sorted(k for k, r in f.items() if in_band(r) and k not in common) for name, f in fields.items()}


def band_mean(f, col):
    """Volume-weighted mean over the common band bins, and its error from the bins' block errors
    taken as independent (neighbouring bins are correlated: a lower bound)."""
    w = [float(f[k]["volume_m3"]) for k in common]
    v = [float(f[k][col]) for k in common]
    se = [float(f[k][col + "_se"]) for k in common]
    total = sum(w)
    return sum(a * b for a, b in zip(w, v)) / total, math.sqrt(sum((a * b) ** 2 for a, b in zip(w, se))) / total


if common:
    extra = "; ".join(
        f"{name} alone: {', '.join(f'(r {int(float(a))}, z {int(float(b))})' for a, b in ks) or 'none'}"
        for name, ks in only.items()
    )
    print(
        f"**On the common band bins.** {len(common)} bins are band bins at both time steps ({extra};"
        " bin indices). Volume-weighted means of the per-bin values over the common bins:\n"
    )
    print("| quantity | t_c/20 | t_c/50 | Δ (t_c/20 − t_c/50) | Δ/σ |")
    print("| --- | --- | --- | --- | --- |")
    for col, label in [
        ("p_pa", "p [Pa]"),
        ("sigma_dev_pa", "σ_dev [Pa]"),
        ("mu_macro", "μ_macro (per bin)"),
        ("s_d_weak", "s_d weak"),
        ("s_d_strong", "s_d strong"),
        ("f_v", "F_v"),
        ("f_dev", "F_dev"),
        ("f_dev_weak", "F_dev weak"),
        ("coordination", "C"),
        ("packing_fraction", "packing fraction"),
    ]:
        b, sb = band_mean(f20, col)
        a, sa = band_mean(f50, col)
        print(f"| {label} | {fmt(b, sb)} | {fmt(a, sa)} | {(b - a) / a:+.2%} | {z_score(a, sa, b, sb):+.1f} |")
    print()
for k, r in rows.items():
    print(
        f"- {k}: dt = {float(r['dt_s']):.4e} s, energy-audit residual {float(r['energy_residual_rel']):.2e} of the"
        f" energy that flowed, {float(r['sim_wall_s']):.0f} s of simulation wall time for the log(s)"
        f" ({line(info[k], 'ended')})"
    )
print()
print("Command: `studies/paper-cell/branches.sh dt-check`, then `studies/paper-cell/branches.sh analyse`.")
