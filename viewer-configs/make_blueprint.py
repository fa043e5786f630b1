"""Writes shearcell.rbl, the Rerun blueprint for `analyze rerun` recordings, from the entity
paths in entity-paths.txt (the same list the Rust exporter is tested against). The recordings
embed the same layout already, with the cameras set from their own cell; this file has them
set for the `demo` preset's cell (below) and is for opening other recordings with it
(`rerun run.rrd shearcell.rbl`) or editing it. The cameras and view titles follow
`Layout` in analyze/src/rerun_view.rs.

Usage: python viewer-configs/make_blueprint.py [OUT.rbl]     (needs rerun-sdk==0.36.3)
"""
import math
import pathlib
import sys

import rerun.blueprint as rrb

# The demo preset's cell (sim/scenes/demo.toml) and top of its packing; analyze rerun's defaults.
R_INNER, R_OUTER, SECTOR_DEG, TOP = 0.00735, 0.055, 60.0, 0.022
CUTAWAY_DEG, STRONG = 6.0, 1.5
BACKGROUND = rrb.Background(kind="SolidColor", color=[236, 236, 236])
NO_GRID = rrb.LineGrid3D(visible=False)

here = pathlib.Path(__file__).resolve().parent
paths = [l.strip() for l in (here / "entity-paths.txt").read_text().splitlines() if l.strip() and not l.startswith("#")]
free, glued, cutaway, strong, walls, map_omega, map_shear = paths


def add(a, b, s):
    return [a[i] + s * b[i] for i in range(3)]


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


sector = math.radians(SECTOR_DEG)
xs = [r * math.cos(sector * k / 128) for k in range(129) for r in (R_INNER, R_OUTER)]
ys = [r * math.sin(sector * k / 128) for k in range(129) for r in (R_INNER, R_OUTER)]
centre = [0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys)), 0.4 * TOP]
diag = math.sqrt((max(xs) - min(xs)) ** 2 + (max(ys) - min(ys)) ** 2 + TOP**2)


def eye(position, target):
    return rrb.EyeControls3D(kind="Orbital", position=position, look_target=target, eye_up=(0, 0, 1))


cell_eye = eye(add(centre, unit([0.3, -1.0, 0.6]), 0.92 * diag), centre)
strong_eye = eye(add(centre, unit([0.3, -1.0, 1.2]), 0.96 * diag), centre)
mid = 0.5 * sector
rm = 0.5 * (R_INNER + R_OUTER)
wedge = [rm * math.cos(mid), rm * math.sin(mid), 0.5 * TOP]
cut_eye = eye(add(add(wedge, [math.sin(mid), -math.cos(mid), 0.0], 0.95 * (R_OUTER - R_INNER)), [0, 0, 1], 0.2 * TOP), wedge)


def view3d(name, contents, eye_controls):
    return rrb.Spatial3DView(
        name=name, origin="/cell", contents=contents, eye_controls=eye_controls, background=BACKGROUND, line_grid=NO_GRID
    )


blueprint = rrb.Blueprint(
    rrb.Horizontal(
        rrb.Vertical(
            view3d("cell: particles by ω/Ω, 0 purple (static) → 1 yellow (rotating)", ["/cell/particles/**", f"/{walls}/**"], cell_eye),
            rrb.Horizontal(
                rrb.Spatial2DView(name="ω/Ω of the (r, z) bins: 0 purple → 1 yellow; r →, z ↑", origin=f"/{map_omega}", background=BACKGROUND),
                rrb.Spatial2DView(name="shear rate of the (r, z) bins: 0 → its maximum; r →, z ↑", origin=f"/{map_shear}", background=BACKGROUND),
            ),
            row_shares=[2, 1],
        ),
        rrb.Vertical(
            view3d(
                f"cut-away: the {CUTAWAY_DEG:.0f}° wedge at φ = {math.degrees(mid):.0f}°, the band's (r, z) section; blue: its plane",
                [f"/{cutaway}/**", f"/{walls}/**"],
                cut_eye,
            ),
            view3d(f"strong network f* > {STRONG}: orange → dark red, thicker, up to f* = {STRONG + 3}", [f"/{strong}/**", f"/{walls}/**"], strong_eye),
        ),
        column_shares=[3, 2],
    ),
    rrb.BlueprintPanel(state="collapsed"),
    rrb.SelectionPanel(state="collapsed"),
    # Follow the data: a recording opens at its last snapshot, the end of the steady window.
    rrb.TimePanel(state="collapsed", timeline="sim_time", play_state="following"),
)
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else here / "shearcell.rbl"
blueprint.save("shearcell", str(out))
print(f"wrote {out}")
