"""Markdown tables of the sweep's key numbers (value ± block standard error) from
results/friction-sweep/sweep.csv, for the findings README.

Usage: findings.py SWEEP_CSV [OUT_DIR]   (OUT_DIR/mu-*/pdf.csv add a table of P(f*) values)
"""
import csv
import math
import sys


def num(v):
    try:
        return float(v)
    except ValueError:
        return math.nan


def cell(r, key, digits=3):
    v, se = r[key], r.get(key + "_se", math.nan)
    if math.isnan(se):
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} ± {se:.{digits}f}"


TABLES = [
    (
        "Macroscopic (band averages)",
        [
            ("mu_macro", "μ_macro = s_D"),
            ("s_d_strong", "s_D strong"),
            ("s_d_weak", "s_D weak"),
            ("f_dev", "F_dev"),
            ("f_dev_strong", "F_dev strong"),
            ("f_dev_weak", "F_dev weak"),
            ("f_v", "F_v"),
            ("f_v_weak", "F_v weak"),
            ("coordination", "C"),
            ("packing_fraction", "φ"),
        ],
    ),
    (
        "Force PDFs of the band contacts (θ_c = 30°)",
        [
            ("normal_all_weak_fraction", "P(f_n* < 1)"),
            ("normal_all_variance", "var f_n*"),
            ("normal_all_tail_slope", "tail slope f_n*"),
            ("normal_compressive_tail_slope", "tail slope f_n* compr."),
            ("normal_tensile_tail_slope", "tail slope f_n* tens."),
            ("normal_compressive_minus_tensile", "⟨f_n*⟩ compr. − tens."),
            ("tangential_all_variance", "var f_t*"),
            ("tangential_all_tail_slope", "tail slope f_t*"),
            ("tangential_compressive_minus_tensile", "⟨f_t*⟩ compr. − tens."),
        ],
    ),
    (
        "Run",
        [
            ("snapshots", "snapshots"),
            ("window_from_s", "window from [s]"),
            ("window_to_s", "to [s]"),
            ("band_bins", "band bins"),
            ("p_pa", "p [Pa]"),
            ("inertial_number", "I"),
            ("r_c_surface_m", "R_c surface [mm]"),
            ("w_surface_m", "W surface [mm]"),
            ("sim_wall_s", "wall [s]"),
            ("energy_residual_rel", "energy residual"),
        ],
    ),
]


def main():
    rows = [{k: num(v) for k, v in r.items()} for r in csv.DictReader(open(sys.argv[1]))]
    for title, cols in TABLES:
        print(f"### {title}\n")
        print("| μ_p |" + "".join(f" {c[1]} |" for c in cols))
        print("|" + " --- |" * (len(cols) + 1))
        for r in rows:
            cells = []
            for key, _ in cols:
                if key in ("snapshots", "band_bins"):
                    cells.append(f" {r[key]:.0f} |")
                elif key in ("sim_wall_s", "p_pa"):
                    cells.append(f" {r[key]:.0f} |" if key == "sim_wall_s" else f" {cell(r, key, 1)} |")
                elif key in ("r_c_surface_m", "w_surface_m"):
                    se = r[key.replace('_m', '_se_m')]
                    cells.append(f" {r[key] * 1e3:.1f} ± {se * 1e3:.1f} |")
                elif key == "energy_residual_rel":
                    cells.append(f" {r[key]:.1e} |")
                elif key == "inertial_number":
                    cells.append(f" {r[key]:.4f} |")
                elif key.startswith("window"):
                    cells.append(f" {r[key]:.2f} |")
                else:
                    cells.append(f" {cell(r, key)} |")
            print(f"| {r['mu_p']:g} |" + "".join(cells))
        print()
    if len(sys.argv) > 2:
        pdf_table(rows, sys.argv[2])


def pdf_table(rows, out):
    """P(f_n*) and P(f_t*) of all band contacts at a few f*, per mu_p (from mu-*/pdf.csv)."""
    import os

    points = [0.05, 0.25, 0.55, 0.95, 1.55, 2.55, 3.55]
    for comp in ("normal", "tangential"):
        print(f"### P(f*) of the {comp} forces of all band contacts, ± Poisson error\n")
        print("| μ_p |" + "".join(f" f* = {x} |" for x in points))
        print("|" + " --- |" * (len(points) + 1))
        for r in rows:
            mu = f"{r['mu_p']:g}"
            path = os.path.join(out, f"mu-{mu}", "pdf.csv")
            if mu == "1":
                path = os.path.join(out, "mu-1.0", "pdf.csv")
            if not os.path.exists(path):
                continue
            pdf = {}
            for q in csv.DictReader(open(path)):
                if q["set"] == "all" and q["component"] == comp:
                    pdf[round(float(q["f_star"]), 2)] = (float(q["pdf"]), float(q["pdf_se"]))
            if not pdf:
                continue
            print(f"| {mu} |" + "".join(f" {pdf[x][0]:.3f} ± {pdf[x][1]:.3f} |" for x in points))
        print()


if __name__ == "__main__":
    main()
