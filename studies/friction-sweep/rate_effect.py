"""The friction sweep at two rates side by side: for every mu_p in both sweep tables, each key
band observable at the slow and the fast rate and their difference in units of the combined
block error. Markdown on stdout.

Usage: rate_effect.py SLOW_SWEEP_CSV FAST_SWEEP_CSV [SLOW_LABEL FAST_LABEL]
"""
import csv
import math
import sys

KEYS = [
    ("f_v", "F_v"),
    ("coordination", "C"),
    ("packing_fraction", "φ"),
    ("mu_macro", "μ_macro"),
    ("f_dev", "F_dev"),
    ("s_d_strong", "s_D strong"),
    ("normal_all_p_head", "P(f_n* = 0.05)"),
    ("normal_all_tail_slope", "tail slope"),
    ("normal_compressive_minus_tensile", "⟨f_n*⟩ compr. − tens."),
    ("inertial_number", "I"),
]


def rows(path):
    with open(path) as f:
        return {float(r["mu_p"]): {k: float(v) if v not in ("", "NaN") else math.nan for k, v in r.items()} for r in csv.DictReader(f)}


def main():
    slow, fast = rows(sys.argv[1]), rows(sys.argv[2])
    ls, lf = (sys.argv[3], sys.argv[4]) if len(sys.argv) > 4 else ("slow", "fast")
    mus = sorted(set(slow) & set(fast))
    for key, label in KEYS:
        print(f"\n**{label}** ({ls} / {lf}, difference in combined block errors)\n")
        print("| μ_p | " + " | ".join(f"{m:g}" for m in mus) + " |")
        print("| --- |" + " --- |" * len(mus))
        cells_s, cells_f, cells_d = [], [], []
        for m in mus:
            a, b = slow[m][key], fast[m][key]
            sa, sb = slow[m].get(key + "_se", math.nan), fast[m].get(key + "_se", math.nan)
            digits = 4 if key == "inertial_number" else 3
            cells_s.append(f"{a:.{digits}f}")
            cells_f.append(f"{b:.{digits}f}")
            se = math.hypot(sa, sb)
            cells_d.append(f"{(a - b) / se:+.1f}" if se > 0 and not math.isnan(se) else "")
        print(f"| {ls} | " + " | ".join(cells_s) + " |")
        print(f"| {lf} | " + " | ".join(cells_f) + " |")
        print("| Δ/σ | " + " | ".join(cells_d) + " |")


if __name__ == "__main__":
    main()
