"""Writes shearcell.rbl, the Rerun blueprint for `analyze rerun` recordings, from the entity
paths in entity-paths.txt (the same list the Rust exporter is tested against). The recordings
embed the same layout already; this file is for opening it on other recordings or editing it.

Usage: python viewer-configs/make_blueprint.py [OUT.rbl]     (needs rerun-sdk==0.36.3)
"""
import pathlib
import sys

import rerun.blueprint as rrb

here = pathlib.Path(__file__).resolve().parent
paths = [l.strip() for l in (here / "entity-paths.txt").read_text().splitlines() if l.strip() and not l.startswith("#")]
free, glued, cutaway, strong, walls, map_omega, map_shear = paths
blueprint = rrb.Blueprint(
    rrb.Horizontal(
        rrb.Spatial3DView(name="shear band (3D)", origin="/cell"),
        rrb.Vertical(
            rrb.Spatial3DView(name="cut-away", origin="/cell", contents=[f"/{cutaway}/**", f"/{walls}/**", f"/{strong}/**"]),
            rrb.Spatial2DView(name="ω/Ω (r, z)", origin=f"/{map_omega}"),
            rrb.Spatial2DView(name="shear rate (r, z)", origin=f"/{map_shear}"),
        ),
    )
)
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else here / "shearcell.rbl"
blueprint.save("shearcell", str(out))
print(f"wrote {out}")
