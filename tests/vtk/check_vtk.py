"""Reads the files of `analyze vtk` back with meshio (an independent VTK XML reader) and checks
one snapshot against a CSV export of the same snapshot (`analyze export`) and the log's scene.

Usage: python check_vtk.py VTKDIR PARTICLES.csv CONTACTS.csv LOG --shear-rate yes|no

- PARTICLES.csv / CONTACTS.csv: `analyze export --what particles|contacts` of one snapshot each;
  the VTK file of that snapshot is found in particles.pvd / contacts.pvd by its time.
- LOG: the run's MCAP log; its /scene message (read with the official MCAP reader) gives the
  radii, the glued particles and the drive Omega = 2 pi f_o.
- --shear-rate: whether `analyze vtk` said it wrote shear_rate_per_s (no: it said it left it out).

Checks: point and cell counts, array names and components, positions, ids, radii, kinds,
velocities, angular velocities, omega/Omega, the shear rate's range; for the contacts the
forces, f*, sliding, the pair ids and the line ends (centre of i, and the partner's image or
the wall contact point), which lie on the particles of the same step when both CSVs are of one
step. Prints one summary line; exits 1 on the first failed check.
"""
import argparse
import csv
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

try:
    import meshio
    import numpy as np
except ImportError as e:  # the shell check tests this first; say it plainly here too
    sys.exit(f"check_vtk.py: {e}: install meshio into .venv (.venv/bin/pip install meshio==5.3.5)")

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

PARTICLE_ARRAYS = ["radius_m", "id", "kind", "velocity_m_per_s", "omega_rad_per_s", "omega_over_Omega"]
CONTACT_ARRAYS = ["f_n_N", "f_t_N", "f_star", "sliding", "wall", "particle_i", "partner"]


def fail(msg):
    print(f"check_vtk.py: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def expect(cond, msg):
    if not cond:
        fail(msg)


def close(a, b, what, rtol=1e-14, atol=0.0):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    expect(a.shape == b.shape, f"{what}: shape {a.shape} vs {b.shape}")
    if not np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True):
        k = np.argmax(np.abs(a - b))
        fail(f"{what}: differs, e.g. {a.ravel()[k]!r} vs {b.ravel()[k]!r}")


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    expect(rows, f"{path}: no rows")
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    return rows, cols


def floats(cols, *names):
    return np.column_stack([np.array(cols[n], dtype=float) for n in names])


def series_file(folder, pvd, time_s):
    """The file of the .pvd entry at time_s (within the log's 1 ns resolution)."""
    root = ET.parse(folder / pvd).getroot()
    expect(root.get("type") == "Collection", f"{pvd}: not a VTK collection")
    sets = root.find("Collection").findall("DataSet")
    expect(sets, f"{pvd}: no data sets")
    times = [float(d.get("timestep")) for d in sets]
    expect(times == sorted(times), f"{pvd}: timesteps not increasing")
    for d in sets:
        expect((folder / d.get("file")).is_file(), f"{pvd}: {d.get('file')} missing")
    match = [d for d, t in zip(sets, times) if abs(t - time_s) < 1e-9]
    expect(len(match) == 1, f"{pvd}: no single entry at t = {time_s} s (times {times[:3]}...)")
    return folder / match[0].get("file"), len(sets)


def scene_of(log):
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, scene in reader.iter_decoded_messages(topics=["/scene"]):
            return scene
    fail(f"{log}: no /scene message")


def flat(a):
    return np.asarray(a).reshape(len(a), -1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", type=Path)
    ap.add_argument("particles_csv")
    ap.add_argument("contacts_csv")
    ap.add_argument("log")
    ap.add_argument("--shear-rate", choices=["yes", "no"], required=True)
    args = ap.parse_args()

    scene = scene_of(args.log)
    sp = scene.particles
    radius = dict(zip(sp.id, sp.radius_m))
    glued = dict(zip(sp.id, sp.glued_to_wall))
    expect(scene.HasField("split_bottom"), "the check expects a split-bottom log")
    omega_drive = 2.0 * math.pi * scene.split_bottom.rotation_hz

    # --- particles ---------------------------------------------------------------------------
    rows, cols = read_csv(args.particles_csv)
    t_p = float(rows[0]["time_s"])
    expect(len(set(cols["step"])) == 1, "the particle CSV must hold one snapshot")
    path, n_files = series_file(args.folder, "particles.pvd", t_p)
    m = meshio.read(path)
    n = len(rows)
    expect(m.points.shape == (n, 3), f"{path.name}: {m.points.shape[0]} points, CSV has {n} rows")
    expect([c.type for c in m.cells] == ["vertex"] and len(m.cells[0].data) == n, f"{path.name}: not {n} vertices")
    names = list(m.point_data)
    want = PARTICLE_ARRAYS + (["shear_rate_per_s"] if args.shear_rate == "yes" else [])
    expect(names == want, f"{path.name}: point arrays {names}, expected {want}")
    close(m.field_data["TimeValue"], [t_p], "TimeValue")
    pos = floats(cols, "pos_x_m", "pos_y_m", "pos_z_m")
    vel = floats(cols, "vel_x_m_per_s", "vel_y_m_per_s", "vel_z_m_per_s")
    ids = np.array(cols["id"], dtype=np.int64)
    close(m.points, pos, "positions")
    expect(np.array_equal(flat(m.point_data["id"]).ravel(), ids), "ids differ from the CSV")
    close(flat(m.point_data["radius_m"]).ravel(), [radius[i] for i in ids], "radii (scene)")
    kind = flat(m.point_data["kind"]).ravel()
    expect(np.array_equal(kind, [1 if glued[i] > 0 else 0 for i in ids]), "kind differs from the scene's glued flags")
    expect(flat(m.point_data["velocity_m_per_s"]).shape == (n, 3), "velocity_m_per_s is not a 3-vector")
    close(m.point_data["velocity_m_per_s"], vel, "velocities")
    close(m.point_data["omega_rad_per_s"], floats(cols, "omega_x_rad_per_s", "omega_y_rad_per_s", "omega_z_rad_per_s"), "omega")
    r2 = pos[:, 0] ** 2 + pos[:, 1] ** 2
    ratio = np.where(r2 > 0, (pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]) / np.where(r2 > 0, r2, 1) / omega_drive, 0)
    w = flat(m.point_data["omega_over_Omega"]).ravel()
    expect(np.isfinite(w).all(), "omega_over_Omega has NaN or Inf")
    close(w, ratio, "omega_over_Omega", rtol=1e-12, atol=1e-12)
    shear = "absent"
    if args.shear_rate == "yes":
        g = flat(m.point_data["shear_rate_per_s"]).ravel()
        finite = g[np.isfinite(g)]
        expect(finite.size > 0 and (finite >= 0).all(), "shear_rate_per_s: no finite values, or negative ones")
        shear = f"{finite.size}/{n} finite, max {finite.max():.3g} 1/s"

    # --- contacts ----------------------------------------------------------------------------
    crow, ccols = read_csv(args.contacts_csv)
    t_c = float(crow[0]["time_s"])
    expect(len(set(ccols["step"])) == 1, "the contact CSV must hold one snapshot")
    cpath, n_cfiles = series_file(args.folder, "contacts.pvd", t_c)
    c = meshio.read(cpath)
    k = len(crow)
    expect([b.type for b in c.cells] == ["line"] and len(c.cells[0].data) == k, f"{cpath.name}: not {k} lines")
    expect(c.points.shape == (2 * k, 3), f"{cpath.name}: {c.points.shape[0]} points for {k} lines")
    cnames = list(c.cell_data)
    expect(cnames == CONTACT_ARRAYS, f"{cpath.name}: cell arrays {cnames}, expected {CONTACT_ARRAYS}")
    cell = {name: flat(c.cell_data[name][0]).ravel() for name in cnames}
    fnv = floats(ccols, "f_normal_x_N", "f_normal_y_N", "f_normal_z_N")
    ftv = floats(ccols, "f_tangential_x_N", "f_tangential_y_N", "f_tangential_z_N")
    f_n = np.linalg.norm(fnv, axis=1)
    close(cell["f_n_N"], f_n, "f_n_N", rtol=1e-12)
    close(cell["f_t_N"], np.linalg.norm(ftv, axis=1), "f_t_N", rtol=1e-12)
    close(cell["f_star"], f_n / f_n.mean(), "f_star", rtol=1e-12)
    expect(np.array_equal(cell["sliding"], [1 if s == "true" else 0 for s in ccols["sliding"]]), "sliding differs")
    is_wall = np.array([s == "wall" for s in ccols["partner_kind"]])
    expect(np.array_equal(cell["wall"], is_wall.astype(int)), "wall flags differ")
    pi = np.array(ccols["particle_i"], dtype=np.int64)
    expect(np.array_equal(cell["particle_i"], pi), "particle_i differs")
    expect(np.array_equal(cell["partner"], np.array(ccols["partner"], dtype=np.int64)), "partner differs")
    # Line ends: the centre of i (contact point + (a_i - overlap/2) n, or + branch on a wall),
    # then the partner's image centre_i - branch, or the wall contact point.
    cp = floats(ccols, "contact_point_x_m", "contact_point_y_m", "contact_point_z_m")
    br = floats(ccols, "branch_x_m", "branch_y_m", "branch_z_m")
    nrm = floats(ccols, "normal_x", "normal_y", "normal_z")
    overlap = np.array(ccols["overlap_m"], dtype=float)
    a_i = np.array([radius[i] for i in pi])
    centre = np.where(is_wall[:, None], cp + br, cp + (a_i - 0.5 * overlap)[:, None] * nrm)
    other = np.where(is_wall[:, None], cp, centre - br)
    ends = c.points.reshape(k, 2, 3)
    close(ends[:, 0], centre, "line starts", rtol=0, atol=1e-15)
    close(ends[:, 1], other, "line ends", rtol=0, atol=1e-15)
    length = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
    a_max = max(sp.radius_m)
    expect(length.max() <= 2 * a_max, f"a contact line of {length.max()} m is longer than 2 a_max = {2 * a_max} m")
    same_step = cols["step"][0] == ccols["step"][0]
    if same_step:
        at = {i: p for i, p in zip(ids, pos)}
        close(ends[:, 0], np.array([at[i] for i in pi]), "line starts vs particle centres", rtol=0, atol=1e-12)
        pj = np.array(ccols["partner"], dtype=np.int64)
        a_j = np.array([radius[j] if not w else 0.0 for j, w in zip(pj, is_wall)])
        pair = ~is_wall
        close(length[pair], (a_i + a_j - overlap)[pair], "pair line lengths vs a_i + a_j - overlap", rtol=1e-9)
    print(
        f"check_vtk.py: ok: {path.name} ({n} points of {n_files} particle files, shear_rate_per_s {shear}), "
        f"{cpath.name} ({k} lines of {n_cfiles} contact files, {int(is_wall.sum())} on walls, longest "
        f"{length.max() / a_max:.2f} a_max){', same step as the particles' if same_step else ''}; read by meshio "
        f"{meshio.__version__}"
    )


if __name__ == "__main__":
    main()
