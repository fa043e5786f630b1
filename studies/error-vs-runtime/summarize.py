"""Table and plot of the error-vs-run-time study from the `analyze sweep` tables of the
time-step ladder (one row per t_c/dt) over several averaging windows.

Usage: summarize.py OUT_DIR SHEAR_S   (OUT_DIR holds window-*/sweep.csv); prints Markdown and
writes OUT_DIR/error-vs-wall.png.
"""
import csv
import glob
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OBS = [
    ("p_pa", "p"),
    ("mu_macro", "mu_macro"),
    ("f_v", "F_v"),
    ("coordination", "C"),
    ("normal_all_variance", "var f_n*"),
    ("normal_all_tail_slope", "tail slope f_n*"),
]
WINDOWS = ["mser", "0.4", "0.2"]


def num(v):
    try:
        return float(v)
    except ValueError:
        return math.nan


def load(out):
    rows = []
    for w in WINDOWS:
        path = os.path.join(out, f"window-{w}", "sweep.csv")
        for r in csv.DictReader(open(path)):
            r = {k: num(v) for k, v in r.items()}
            r["window"] = w
            rows.append(r)
    return rows


def main():
    out, shear_s = sys.argv[1], float(sys.argv[2])
    rows = load(out)
    finest = max(r["tc_over_dt"] for r in rows)
    ref = next(r for r in rows if r["tc_over_dt"] == finest and r["window"] == "mser")
    print("# Error against run time: the demo cell over a ladder of time steps\n")
    print(
        f"One preparation (demo preset, t_c/dt = 50), then branches sheared for {shear_s} s at mu_p = 0.5 with the "
        "t_c/dt of the table; each analysed over its MSER window (`mser`, to the end of the branch) and over windows "
        "of 0.4 s and 0.2 s that start 0.2 s after the shear starts, which is what runs of 0.6 s and 0.4 s give. "
        f"Deviations are relative to t_c/dt = {finest:.0f} with the MSER window (`ref`); `±` is the combined block "
        "standard error of the two. Wall time: the branch's simulation wall time scaled to the simulated span the "
        "window needs (shear start to window end). The energy residual is the audit's |residual| over the energy "
        "that flowed (work of gravity and walls, dissipation) during the whole shearing of the branch."
    )
    print()
    print("| t_c/dt | window | snapshots | wall [s] | energy residual |" + "".join(f" {n} |" for _, n in OBS))
    print("|" + " --- |" * (5 + len(OBS)))
    pts = []
    for r in sorted(rows, key=lambda r: (r["tc_over_dt"], WINDOWS.index(r["window"]))):
        mser = next(q for q in rows if q["window"] == "mser" and q["tc_over_dt"] == r["tc_over_dt"])
        t_shear = mser["window_to_s"] - mser["shear_s"]
        wall = r["sim_wall_s"] * (r["window_to_s"] - t_shear) / mser["shear_s"]
        cells = []
        for key, _ in OBS:
            x, x0 = r[key], ref[key]
            if r is ref:
                cells.append(f" {x:.4g} ± {r[key + '_se']:.2g} (ref) |")
            else:
                se = math.hypot(r[key + "_se"], ref[key + "_se"])
                cells.append(f" {(x - x0) / abs(x0):+.3f} ± {se / abs(x0):.3f} |")
        print(
            f"| {r['tc_over_dt']:.0f} | {r['window']} | {r['snapshots']:.0f} | {wall:.0f} | "
            f"{r['energy_residual_rel']:.2e} |" + "".join(cells)
        )
        if r is not ref:
            dev = abs(r["mu_macro"] - ref["mu_macro"]) / abs(ref["mu_macro"])
            se = math.hypot(r["mu_macro_se"], ref["mu_macro_se"]) / abs(ref["mu_macro"])
            pts.append((wall, dev, se, r["tc_over_dt"], r["window"]))
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8))
    for w, marker in zip(WINDOWS, "os^"):
        p = [q for q in pts if q[4] == w]
        a.errorbar([q[0] for q in p], [q[1] for q in p], yerr=[q[2] for q in p], fmt=marker, capsize=3, label=f"window {w}")
        for q in p:
            a.annotate(f"{q[3]:.0f}", (q[0], q[1]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    a.set_xscale("log")
    a.set_xlabel("simulation wall time [s]")
    a.set_ylabel("|mu_macro - ref| / ref  (bars: standard error)")
    a.set_title("band mu_macro against wall time (labels: t_c/dt)")
    a.legend()
    m = sorted((r["sim_wall_s"], r["energy_residual_rel"], r["tc_over_dt"]) for r in rows if r["window"] == "mser")
    b.loglog([q[0] for q in m], [q[1] for q in m], "o-")
    for q in m:
        b.annotate(f"{q[2]:.0f}", (q[0], q[1]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    b.set_xlabel("simulation wall time [s]")
    b.set_ylabel("energy-audit residual / energy flow")
    b.set_title("integration error against wall time (labels: t_c/dt)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "error-vs-wall.png"), dpi=110)
    print("\n![error against wall time](error-vs-wall.png)")


if __name__ == "__main__":
    main()
