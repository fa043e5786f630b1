"""The band observables the paper-cell comparisons print, and reading a sweep table (CSV)."""
import csv
import math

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
