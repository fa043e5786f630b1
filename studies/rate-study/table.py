#!/usr/bin/env python3
"""The rate table and its figure from the committed per-branch outputs of the rate study.

Reads OUT/runs/mu-M_fo-F/{sweep/sweep.csv, pdf-summary.csv, info.txt} (written by
studies/rate-study/run.sh; no log is needed) and writes
  OUT/rate-table.csv, OUT/rate-table.parquet   one row per (mu_p, f_o), every value with `_se`
  OUT/rate-table.md                             the same as a Markdown table (value ± error)
  OUT/rate-vs-inertial-number.png, .svg        each observable against I, one curve per mu_p
  OUT/rate-moves.md                             per mu_p and observable, the change between the
                                                two slowest rates and that change over its error
Errors are the block standard errors of the analysis (5 blocks of the steady window).

Usage: runs/venv/bin/python studies/rate-study/table.py results/rate-study
(needs polars and matplotlib: `python3 -m venv runs/venv && runs/venv/bin/pip install polars matplotlib`)
"""

import csv
import math
import re
import sys
from pathlib import Path

# (column in the table, source column in sweep.csv, label in the figure and the Markdown table)
OBSERVABLES = [
    ("inertial_number", "inertial_number", "I (band)"),
    ("f_v", "f_v", "F_v"),
    ("coordination", "coordination", "C"),
    ("packing_fraction", "packing_fraction", "φ"),
    ("mu_macro", "mu_macro", "μ_macro"),
    ("f_dev", "f_dev", "F_dev"),
    ("s_d_strong", "s_d_strong", "s_D strong"),
    ("s_d_weak", "s_d_weak", "s_D weak"),
    ("p_head", "normal_all_p_head", "P(f_n* = 0.05)"),
    ("tail_slope", "normal_all_tail_slope", "tail slope of P(f_n*)"),
    ("compressive_minus_tensile", "normal_compressive_minus_tensile", "⟨f_n*⟩ compr. − tens."),
    ("gamma_dot_per_s", "gamma_dot_per_s", "γ̇ [1/s]"),
    ("p_pa", "p_pa", "p [Pa]"),
]
NAME = re.compile(r"^mu-(?P<mu>[0-9.]+)_fo-(?P<fo>[0-9.]+)$")


def read_row(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if len(rows) != 1:
        sys.exit(f"{path}: expected one row, found {len(rows)}")
    return rows[0]


def scene_rotation_hz(info):
    """f_o as the log's scene records it, to check against the folder's name."""
    m = re.search(r"rotation_hz\s*=\s*([0-9.eE+-]+)", info)
    return float(m.group(1)) if m else None


def load(out):
    rows = []
    for d in sorted((out / "runs").iterdir()):
        m = NAME.match(d.name)
        if not m or not (d / "sweep" / "sweep.csv").exists():
            continue
        mu, fo = float(m["mu"]), float(m["fo"])
        s = read_row(d / "sweep" / "sweep.csv")
        if abs(float(s["mu_p"]) - mu) > 1e-12:
            sys.exit(f"{d}: sweep.csv has mu_p = {s['mu_p']}, the folder says {mu}")
        info = (d / "info.txt").read_text() if (d / "info.txt").exists() else ""
        rev = re.search(r"git (\S+)", info)
        row = {
            "mu_p": mu,
            "rotation_hz": fo,
            "shear_s": float(s["shear_s"]),
            "strain_turns": fo * float(s["shear_s"]),
            "snapshots": int(float(s["snapshots"])),
            "window_from_s": float(s["window_from_s"]),
            "window_to_s": float(s["window_to_s"]),
            "sim_wall_s": float(s["sim_wall_s"]),
            "git_revision": rev.group(1) if rev else "",
        }
        for col, src, _ in OBSERVABLES:
            row[col] = float(s[src])
            row[col + "_se"] = float(s[src + "_se"])
        rows.append(row)
    # The rate table holds the mu_p sheared at more than one rate; branches of the sweep at one
    # rate only (analysed into the same folder) are left to the friction-sweep tables.
    rates = {}
    for r in rows:
        rates.setdefault(r["mu_p"], set()).add(r["rotation_hz"])
    rows = [r for r in rows if len(rates[r["mu_p"]]) > 1]
    rows.sort(key=lambda r: (r["mu_p"], -r["rotation_hz"]))
    return rows


def fmt(v, se):
    if not math.isfinite(v):
        return "n/a"
    if not (math.isfinite(se) and se > 0):
        return f"{v:.4g}"
    d = max(0, 1 - math.floor(math.log10(se)))
    return f"{v:.{d}f} ± {se:.{d}f}"


def write_tables(rows, out):
    import polars as pl

    df = pl.DataFrame(rows)
    df.write_csv(out / "rate-table.csv")
    df.write_parquet(out / "rate-table.parquet")
    head = ["μ_p", "f_o [1/s]", "shear [s]", "snaps"] + [label for _, _, label in OBSERVABLES]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in rows:
        cells = [f"{r['mu_p']:g}", f"{r['rotation_hz']:g}", f"{r['shear_s']:.1f}", str(r["snapshots"])]
        cells += [fmt(r[c], r[c + "_se"]) for c, _, _ in OBSERVABLES]
        lines.append("| " + " | ".join(cells) + " |")
    (out / "rate-table.md").write_text("\n".join(lines) + "\n")


def write_moves(rows, out):
    """The change of each observable between the two slowest rates of each mu_p, over the error
    of the difference (the two block errors added in quadrature)."""
    lines = []
    mus = sorted({r["mu_p"] for r in rows})
    shown = [o for o in OBSERVABLES if o[0] not in ("gamma_dot_per_s",)]
    for mu in mus:
        pts = sorted((r for r in rows if r["mu_p"] == mu), key=lambda r: r["rotation_hz"])
        if len(pts) < 2:
            continue
        slow, next_ = pts[0], pts[1]
        if not lines:
            lines.append(f"Change from f_o = {next_['rotation_hz']:g} to {slow['rotation_hz']:g} 1/s "
                         "(value at the slower rate minus the faster), and that change over its error "
                         "(block errors in quadrature); |Δ/σ| > 2 in bold.\n")
            lines.append("| μ_p | " + " | ".join(label for _, _, label in shown) + " |")
            lines.append("|" + " --- |" * (len(shown) + 1))
        cells = [f"{mu:g}"]
        for col, _, _ in shown:
            d = slow[col] - next_[col]
            sig = math.hypot(slow[col + "_se"], next_[col + "_se"])
            z = d / sig if sig > 0 else math.nan
            txt = f"{d:+.4g} ({z:+.1f}σ)" if math.isfinite(d) else "n/a"
            cells.append(f"**{txt}**" if math.isfinite(z) and abs(z) > 2 else txt)
        lines.append("| " + " | ".join(cells) + " |")
    (out / "rate-moves.md").write_text("\n".join(lines) + "\n")


def draw(rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    shown = [o for o in OBSERVABLES if o[0] not in ("inertial_number",)]
    cols = 4
    nrows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.0 * cols, 3.1 * nrows), constrained_layout=True)
    mus = sorted({r["mu_p"] for r in rows})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (col, _, label) in zip(axes.flat, shown):
        for k, mu in enumerate(mus):
            pts = sorted((r for r in rows if r["mu_p"] == mu), key=lambda r: r["inertial_number"])
            x = [r["inertial_number"] for r in pts]
            xe = [r["inertial_number_se"] for r in pts]
            y = [r[col] for r in pts]
            ye = [r[col + "_se"] for r in pts]
            if not any(math.isfinite(v) for v in y):
                continue
            ax.errorbar(x, y, yerr=ye, xerr=xe, marker="o", ms=4, capsize=3, color=colours[k % len(colours)],
                        label=f"μp = {mu:g}")
        ax.set_xscale("log")
        ax.set_xlim(8e-4, 2e-2)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("inertial number I in the band")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(shown):]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    spare = list(axes.flat)[len(shown):]
    if spare:
        spare[0].legend(handles, labels, loc="center", title="particle friction", frameon=True)
    else:
        fig.legend(handles, labels, loc="outside lower center", ncols=len(mus))
    fig.suptitle("sweep cell sheared a quarter turn at f_o = 0.0625, 0.025, 0.01 1/s: band averages against I"
                 " (block errors)")
    for ext in ("png", "svg"):
        fig.savefig(out / f"rate-vs-inertial-number.{ext}", dpi=110)


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/rate-study")
    rows = load(out)
    if not rows:
        sys.exit(f"{out}/runs: no analysed branch (mu-M_fo-F/sweep/sweep.csv) found")
    write_tables(rows, out)
    write_moves(rows, out)
    draw(rows, out)
    print(f"{len(rows)} rows -> {out}/rate-table.csv, .parquet, .md, rate-vs-inertial-number.png/.svg")


if __name__ == "__main__":
    main()
