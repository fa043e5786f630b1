"""Compares shearcell's per-particle forces and torques and its 2000-step statistics with
LAMMPS's on the shared bed. Plain Python (no numpy). Writes a Markdown report on stdout.

Usage: python3 compare.py LAMMPS_DIR SHEARCELL_DIR
  LAMMPS_DIR: forces.dump (in.forces) and log.crosscheck (in.crosscheck)
  SHEARCELL_DIR: forces-step0.csv, forces-step10.csv, thermo.csv (the `crosscheck` example)
"""
import csv
import math
import sys


def read_dump(path):
    """{step: {id: (fx, fy, fz, tx, ty, tz)}} from a LAMMPS custom dump."""
    out, step, cols = {}, None, None
    with open(path) as f:
        lines = iter(f)
        for line in lines:
            if line.startswith("ITEM: TIMESTEP"):
                step = int(next(lines))
                out[step] = {}
            elif line.startswith("ITEM: ATOMS"):
                cols = line.split()[2:]
            elif line.startswith("ITEM:"):
                continue
            elif cols and step is not None:
                v = line.split()
                if len(v) != len(cols):
                    continue
                row = dict(zip(cols, v))
                out[step][int(row["id"])] = tuple(float(row[k]) for k in ("fx", "fy", "fz", "tqx", "tqy", "tqz"))
    return out


def read_ours(path):
    with open(path) as f:
        return {
            int(r["id"]): (
                tuple(float(r[k]) for k in ("fx", "fy", "fz", "tx", "ty", "tz")),
                float(r["scale"]),
                r["fresh_sliding"] == "1",
                r["wall_contact"] == "1",
            )
            for r in csv.DictReader(f)
        }


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def diff(a, b):
    return norm([x - y for x, y in zip(a, b)])


def quantiles(xs):
    xs = sorted(xs)
    if not xs:
        return "n/a"
    q = lambda p: xs[min(len(xs) - 1, int(p * len(xs)))]
    return f"median {q(0.5):.2e}, 99% {q(0.99):.2e}, max {xs[-1]:.2e}"


def force_section(step, lmp, ours, exclude_fresh):
    rows = []
    f_rel, t_rel, t_wall = [], [], []
    excluded = 0
    for pid, (f_ours, scale, fresh, on_wall) in ours.items():
        if exclude_fresh and fresh:
            excluded += 1
            continue
        l = lmp[pid]
        f_rel.append(diff(f_ours[:3], l[:3]) / scale)
        # Torque scale: force scale times the particle's radius is not in the dump; use the
        # magnitude of the torque pair itself, floored by scale * 1e-3 m (a radius ~1 mm).
        t_scale = scale * 1.1e-3
        (t_wall if on_wall else t_rel).append(diff(f_ours[3:], l[3:]) / t_scale)
    rows.append(f"### Step {step}\n")
    rows.append(f"- particles compared: {len(f_rel)} (excluded {excluded} with a fresh contact whose dashpot alone exceeds mu f_n)")
    rows.append(f"- force |f_ours - f_lammps| / (sum of contact force magnitudes + weight): {quantiles(f_rel)}")
    rows.append(f"- torque, particles off the floor, |t_ours - t_lammps| / (force scale x 1.1 mm): {quantiles(t_rel)}")
    rows.append(f"- torque, particles on the floor (LAMMPS wall/gran lever differs): {quantiles(t_wall)}")
    return "\n".join(rows) + "\n", f_rel, t_rel


def read_thermo_lammps(path):
    rows, cols = {}, None
    with open(path) as f:
        for line in f:
            s = line.split()
            if s[:1] == ["Step"]:
                cols = s
                continue
            if cols and len(s) == len(cols):
                try:
                    rows[int(s[0])] = dict(zip(cols, map(float, s)))
                except ValueError:
                    cols = None
            elif cols:
                cols = None
    return rows


def main():
    lmp_dir, ours_dir = sys.argv[1], sys.argv[2]
    dump = read_dump(f"{lmp_dir}/forces.dump")
    print("# shearcell vs LAMMPS on the shared bed (38148 spheres, paper law, mu = 0.5)\n")
    s0, f0, t0 = force_section(0, dump[0], read_ours(f"{ours_dir}/forces-step0.csv"), True)
    print(s0)
    s10, _, _ = force_section(10, dump[10], read_ours(f"{ours_dir}/forces-step10.csv"), False)
    print(s10)
    lt = read_thermo_lammps(f"{lmp_dir}/log.crosscheck")
    with open(f"{ours_dir}/thermo.csv") as f:
        ot = {int(r["step"]): r for r in csv.DictReader(f)}
    print("### Statistics along 2000 steps (same law, dt, packing; limit_damping on both sides)\n")
    print("| step | KE trans LAMMPS [J] | KE trans ours [J] | rel. diff | KE rot LAMMPS [J] | KE rot ours [J] | rel. diff | Z LAMMPS | Z ours | rel. diff |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    worst = {"ke": 0.0, "rot": 0.0, "z": 0.0}
    for step in sorted(set(lt) & set(ot)):
        l, o = lt[step], ot[step]
        ke_l, ke_o = l["KinEng"], float(o["ke_translational_j"])
        r_l, r_o = l["c_rot"], float(o["ke_rotational_j"])
        z_l, z_o = l["c_z"], float(o["coordination"])
        rel = lambda a, b: (b - a) / a if a else 0.0
        worst["ke"] = max(worst["ke"], abs(rel(ke_l, ke_o)))
        worst["rot"] = max(worst["rot"], abs(rel(r_l, r_o)))
        worst["z"] = max(worst["z"], abs(rel(z_l, z_o)))
        print(f"| {step} | {ke_l:.6e} | {ke_o:.6e} | {rel(ke_l, ke_o):+.2e} | {r_l:.4e} | {r_o:.4e} | {rel(r_l, r_o):+.2e} | {z_l:.5f} | {z_o:.5f} | {rel(z_l, z_o):+.2e} |")
    print()
    ok = max(f0) < 1e-10 and max(t0) < 1e-9 and worst["ke"] < 0.02 and worst["rot"] < 0.05 and worst["z"] < 0.005
    print(f"Tolerances: step-0 forces <= 1e-10 and torques off the floor <= 1e-9 relative; along 2000 steps translational KE within 2 %, rotational KE within 5 %, coordination within 0.5 %. Result: {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
