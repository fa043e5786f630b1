"""Angular-velocity profile and containment check of a split-bottom log.

Reads the scene (geometry, Omega, sector), the run events (phase times) and the particle
snapshots of the last `--window` seconds of shearing; bins omega/Omega = v_phi/(r Omega) of free
particles in r at three heights (bottom, middle, surface layer), fits 1/2 + 1/2 erf((r - R_c)/W)
by least squares, and counts particles outside the cell in every snapshot. Writes Markdown.

Usage: python band.py LOG [--window SECONDS]
Needs: mcap, mcap-protobuf-support, numpy.
"""
import math
import sys

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def erf_fit(r, w):
    """Least-squares fit of w = 1/2 + 1/2 erf((r - rc)/width) on a grid then refined."""
    best = (np.inf, None, None)
    erf = np.vectorize(math.erf)
    for rc in np.linspace(r.min(), r.max(), 120):
        for width in np.geomspace(1e-4, 0.05, 80):
            res = np.sum((w - (0.5 + 0.5 * erf((r - rc) / width))) ** 2)
            if res < best[0]:
                best = (res, rc, width)
    return best[1], best[2]


class Cell:
    """The split-bottom parameters, from the Scene message or (logs written before it carried
    them) from the scene TOML stored verbatim in the log, with the paper's defaults."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def cell(scene):
    if scene.HasField("split_bottom"):
        return scene.split_bottom
    import tomllib

    t = tomllib.loads(scene.scene_toml)["split_bottom"]
    glued = sum(1 for g in scene.particles.glued_to_wall if g)
    return Cell(
        r_inner_m=t.get("r_inner", 0.0147), r_split_m=t.get("r_split", 0.085), r_outer_m=t.get("r_outer", 0.11),
        sector_deg=t.get("sector_deg", 90.0), rotation_hz=t.get("rotation_hz", 0.01),
        free_particles=t["particles"], glued_particles=glued, mu_shear=tomllib.loads(scene.scene_toml)["contact"]["mu"],
    )


def main():
    path = sys.argv[1]
    window = float(sys.argv[sys.argv.index("--window") + 1]) if "--window" in sys.argv else 0.3
    scene, events, snaps = None, [], []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, ch, _, d in reader.iter_decoded_messages(topics=["/scene", "/events", "/particles"]):
            if ch.topic == "/scene":
                scene = d
            elif ch.topic == "/events":
                events.append(d)
            else:
                snaps.append((d.time_s, np.array(d.position_m).reshape(-1, 3), np.array(d.velocity_m_per_s).reshape(-1, 3)))
    sb = cell(scene)
    omega = 2 * math.pi * sb.rotation_hz
    theta = math.radians(sb.sector_deg)
    free = np.array(scene.particles.glued_to_wall) == 0
    radius = np.array(scene.particles.radius_m)
    rot = [e for e in events if e.WhichOneof("kind") == "rotation_started"]
    prep = [e for e in events if e.WhichOneof("kind") == "preparation_finished"]
    stop = [e for e in events if e.WhichOneof("kind") == "run_stopped"]
    t_rot = rot[0].time_s if rot else 0.0
    t_end = snaps[-1][0]
    out = []
    out.append(f"# Shear band of `{scene.name}` ({path})\n")
    out.append(f"- cell: R_i = {sb.r_inner_m*1e3:.2f} mm, R_s = {sb.r_split_m*1e3:.2f} mm, R_o = {sb.r_outer_m*1e3:.2f} mm, sector {sb.sector_deg:g}°, "
               f"{sb.free_particles} free + {sb.glued_particles} glued particles, f_o = {sb.rotation_hz} 1/s, mu_p = {sb.mu_shear}")
    if prep:
        pf = prep[0].preparation_finished
        out.append(f"- preparation: settled at t = {prep[0].time_s:.3f} s simulated (kinetic/elastic = {pf.kinetic_energy_j/pf.elastic_energy_j:.2e}), {getattr(pf, 'wall_s', float('nan')):.1f} s wall")
    if stop:
        rs_ = stop[-1].run_stopped
        wall = getattr(rs_, "wall_s", float("nan"))
        shear_wall = wall - (getattr(prep[0].preparation_finished, "wall_s", float("nan")) if prep else 0.0)
        out.append(f"- shearing: {t_end - t_rot:.3f} s simulated ({(t_end - t_rot) * sb.rotation_hz:.3f} turns), {shear_wall:.1f} s wall; total {wall:.1f} s wall")
    # Containment over every snapshot.
    worst = 0
    for t, p, _ in snaps:
        r = np.hypot(p[:, 0], p[:, 1])
        phi = np.arctan2(p[:, 1], p[:, 0])
        # A particle has left when its centre is beyond a wall or a face (touching a wall with
        # some overlap is a contact, not an escape).
        outside = (r < sb.r_inner_m) | (r > sb.r_outer_m) | (p[:, 2] < 0) | (phi < 0) | (phi >= theta)
        worst = max(worst, int(np.sum(outside & free)))
    out.append(f"- containment: {len(snaps)} snapshots, largest number of free particles with the centre outside the cell in one snapshot: {worst}\n")
    sel_snaps = [s for s in snaps if s[0] >= t_end - window and s[0] > t_rot]
    rs, ws, zs = [], [], []
    for _, p, v in sel_snaps:
        p, v = p[free], v[free]
        r = np.hypot(p[:, 0], p[:, 1])
        rs.append(r)
        ws.append((p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0]) / r / r / omega)
        zs.append(p[:, 2])
    rs, ws, zs = map(np.concatenate, (rs, ws, zs))
    h = np.percentile(zs, 99)
    d = 2 * radius.mean()
    out.append(f"Profile of omega/Omega over the last {window} s of shearing ({len(sel_snaps)} snapshots), surface at z ≈ {h*1e3:.1f} mm (99th percentile of particle heights), bins of r:\n")
    out.append("| layer | z range [mm] | R_c [mm] (erf fit) | W [mm] | omega/Omega = 1/2 at r [mm] (interpolated) |")
    out.append("| --- | --- | --- | --- | --- |")
    profiles = []
    for label, lo, hi in [("bottom", 0.0, 2 * d), ("middle", 0.5 * h - d, 0.5 * h + d), ("surface", h - 2 * d, h + d)]:
        m = (zs >= lo) & (zs < hi)
        rc, width = erf_fit(rs[m], ws[m])
        edges = np.linspace(sb.r_inner_m, sb.r_outer_m, 17)
        idx = np.digitize(rs[m], edges)
        prof = [(0.5 * (edges[k - 1] + edges[k]), ws[m][idx == k].mean()) for k in range(1, len(edges)) if np.sum(idx == k) > 10]
        half = next((r1 + (0.5 - w1) * (r2 - r1) / (w2 - w1) for (r1, w1), (r2, w2) in zip(prof, prof[1:]) if w1 < 0.5 <= w2), float("nan"))
        out.append(f"| {label} | {lo*1e3:.1f}–{hi*1e3:.1f} | {rc*1e3:.1f} | {width*1e3:.1f} | {half*1e3:.1f} |")
        profiles.append((label, prof))
    out.append("\nBinned omega/Omega (r in mm: value):\n")
    for label, prof in profiles:
        out.append(f"- {label}: " + ", ".join(f"{r*1e3:.1f}: {w:.2f}" for r, w in prof))
    # Steadiness: the surface band centre in consecutive windows of the same length.
    out.append("\nSteadiness: surface-layer erf fit in consecutive windows of shearing:\n")
    out.append("| window [s after rotation start] | R_c [mm] | W [mm] |")
    out.append("| --- | --- | --- |")
    t_last = t_end - t_rot
    for k in (2, 1, 0):
        a, b = t_last - (k + 1) * window, t_last - k * window
        if a < 0:
            continue
        sel = [x for x in snaps if a + t_rot < x[0] <= b + t_rot]
        rr, ww = [], []
        for _, p, v in sel:
            p, v = p[free], v[free]
            m = p[:, 2] >= h - 2 * d
            r = np.hypot(p[m, 0], p[m, 1])
            rr.append(r)
            ww.append((p[m, 0] * v[m, 1] - p[m, 1] * v[m, 0]) / r / r / omega)
        if rr:
            rc, width = erf_fit(np.concatenate(rr), np.concatenate(ww))
            out.append(f"| {a:.2f}–{b:.2f} | {rc*1e3:.1f} | {width*1e3:.1f} |")
    print("\n".join(out))


if __name__ == "__main__":
    main()
