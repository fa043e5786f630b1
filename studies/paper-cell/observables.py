"""The band observables the paper-cell comparisons print, and reading a sweep table (CSV)."""
import csv
import math
from pathlib import Path

# (column of sweep.csv, label)
BAND = [
    ("p_pa", "p [Pa]"),
    ("sigma_dev_pa", "σ_dev [Pa]"),
    ("mu_macro", "μ_macro"),
    ("s_d_weak", "s_d weak"),
    ("s_d_strong", "s_d strong"),
    ("f_v", "F_v"),
    ("f_v_weak", "F_v weak"),
    ("f_v_strong", "F_v strong"),
    ("f_dev", "F_dev"),
    ("f_dev_weak", "F_dev weak"),
    ("f_dev_strong", "F_dev strong"),
    ("coordination", "C"),
    ("packing_fraction", "packing fraction"),
    ("weak_fraction", "weak fraction"),
    ("gamma_dot_per_s", "γ̇ [1/s]"),
    ("inertial_number", "I"),
    ("normal_all_variance", "var f_n*"),
    ("normal_all_p_head", "P(f_n* = 0.05)"),
    ("normal_all_tail_slope", "tail slope f_n*"),
    ("normal_compressive_mean", "⟨f_n*⟩ compressive"),
    ("normal_tensile_mean", "⟨f_n*⟩ tensile"),
    ("r_c_surface_m", "R_c at the surface [m]"),
    ("w_surface_m", "W at the surface [m]"),
]


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def value_se(row, col):
    """The value of `col` and its block standard error (`col_se`, or `..._se_m` for lengths)."""
    v = num(row.get(col))
    se = num(row.get(col + "_se"))
    if not math.isfinite(se) and col.endswith("_m"):
        se = num(row.get(col[: -len("_m")] + "_se_m"))
    return v, se


def fmt(v, se):
    if not math.isfinite(v):
        return "–"
    digits = 4 if abs(v) < 10 else 1
    if abs(v) < 1e-2 and v != 0:
        return f"{v:.4e} ± {se:.1e}"
    return f"{v:.{digits}f} ± {se:.{digits}f}"


def z_score(a, sa, b, sb):
    s = math.hypot(sa, sb)
    return (b - a) / s if s > 0 else math.nan


def window(row):
    """A sweep row's window: times, snapshots and band bins."""
    return (
        f"{float(row['window_from_s']):.2f}–{float(row['window_to_s']):.2f} s"
        f" ({int(float(row['snapshots']))} snapshots, {int(float(row['band_bins']))} band bins)"
    )


def print_comparison(ref, other, ref_name, other_name, ratio_name):
    """The table of every band observable of two sweep rows: value ± block error of each, the
    relative difference (other / ref − 1) and Δ/σ (σ: the two block errors combined)."""
    print(f"| quantity | {ref_name} | {other_name} | {ratio_name} | Δ/σ |")
    print("| --- | --- | --- | --- | --- |")
    for col, label in BAND:
        a, sa = value_se(ref, col)
        b, sb = value_se(other, col)
        if not (math.isfinite(a) or math.isfinite(b)):
            continue
        rel = (b / a - 1) if a else math.nan
        print(f"| {label} | {fmt(a, sa)} | {fmt(b, sb)} | {rel:+.1%} | {z_score(a, sa, b, sb):+.1f} |")
    print()


def print_overview(pairs, names):
    """One table over several μ_p: per observable and μ_p, other / ref − 1 and Δ/σ.
    `pairs`: {μ_p: (ref row, other row)}; `names`: the column heading of each μ_p."""
    mus = sorted(pairs)
    print("| quantity | " + " | ".join(names[m] for m in mus) + " |")
    print("| --- |" + " --- |" * len(mus))
    for col, label in BAND:
        cells = []
        for m in mus:
            ref, other = pairs[m]
            a, sa = value_se(ref, col)
            b, sb = value_se(other, col)
            if not (math.isfinite(a) and math.isfinite(b)) or a == 0:
                cells.append("–")
                continue
            cells.append(f"{b / a - 1:+.1%} ({z_score(a, sa, b, sb):+.1f} σ)")
        if all(c == "–" for c in cells):
            continue
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()


def print_values(rows, names):
    """One table of every band observable over several μ_p: value ± block error.
    `rows`: {μ_p: sweep row}; `names`: the column heading of each μ_p."""
    mus = sorted(rows)
    print("| quantity | " + " | ".join(names[m] for m in mus) + " |")
    print("| --- |" + " --- |" * len(mus))
    for col, label in BAND:
        cells = [fmt(*value_se(rows[m], col)) for m in mus]
        if all(c == "–" for c in cells):
            continue
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()


# Per-bin columns of fields.csv compared on common band bins: (column, label)
BIN_COLUMNS = [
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
]


def read_fields(folder):
    """The bins of folder/fields.csv, keyed by (bin_r, bin_z)."""
    with open(Path(folder) / "fields.csv", newline="") as f:
        return {(r["bin_r"], r["bin_z"]): r for r in csv.DictReader(f)}


def in_band(r):
    return float(r["in_band"]) > 0.5


def band_mean(f, keys, col):
    """Volume-weighted mean of a per-bin column over the bins `keys`, and its error from the bins'
    block errors taken as independent (neighbouring bins are correlated: a lower bound)."""
    w = [float(f[k]["volume_m3"]) for k in keys]
    v = [float(f[k][col]) for k in keys]
    se = [float(f[k][col + "_se"]) for k in keys]
    total = sum(w)
    return sum(a * b for a, b in zip(w, v)) / total, math.sqrt(sum((a * b) ** 2 for a, b in zip(w, se))) / total


def print_common_bins(fa, fb, name_a, name_b, where):
    """Band averages over the bins that are band bins in both `fa` and `fb` (read_fields), the
    bins only one of them has, and the table a against b (Δ = a − b, relative to b)."""
    common = sorted(k for k, r in fa.items() if in_band(r) and k in fb and in_band(fb[k]))
    if not common:
        print(f"No bin is a band bin {where}.\n")
        return
    only = {
        name: sorted(k for k, r in f.items() if in_band(r) and k not in common)
        for name, f in ((name_a, fa), (name_b, fb))
    }
    extra = "; ".join(
        f"{name} alone: {', '.join(f'(r {int(float(a))}, z {int(float(b))})' for a, b in ks) or 'none'}"
        for name, ks in only.items()
    )
    print(
        f"**On the common band bins.** {len(common)} bins are band bins {where} ({extra};"
        " bin indices). Volume-weighted means of the per-bin values over the common bins:\n"
    )
    print(f"| quantity | {name_a} | {name_b} | Δ ({name_a} − {name_b}) | Δ/σ |")
    print("| --- | --- | --- | --- | --- |")
    for col, label in BIN_COLUMNS:
        a, sa = band_mean(fa, common, col)
        b, sb = band_mean(fb, common, col)
        print(f"| {label} | {fmt(a, sa)} | {fmt(b, sb)} | {(a - b) / b:+.2%} | {z_score(b, sb, a, sa):+.1f} |")
    print()
