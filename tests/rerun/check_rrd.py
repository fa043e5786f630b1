"""Checks an `analyze rerun` recording with the official Rerun CLI (rerun-sdk 0.36.3):
`rerun rrd verify` must pass, and `rerun rrd print` must list every entity path of
viewer-configs/entity-paths.txt, the dynamic ones with one row per snapshot, the static ones
(walls, maps) with one row, and the embedded blueprint with the cameras of its three 3D views
and its time panel's play state.

Usage: check_rrd.py RERUN_CLI RECORDING SNAPSHOTS
"""
import pathlib
import re
import subprocess
import sys

STATIC = {"cell/walls", "maps/omega_over_Omega", "maps/shear_rate"}


def main() -> int:
    cli, rrd, snapshots = sys.argv[1], sys.argv[2], int(sys.argv[3])
    subprocess.run([cli, "rrd", "verify", rrd], check=True)
    out = subprocess.run([cli, "rrd", "print", rrd], check=True, capture_output=True, text=True).stdout
    rows = {}
    for m in re.finditer(r"^Chunk\(\S+\) with (\d+) rows \([^)]*\) - /(\S+) - data columns: \[([^\]]*)\]", out, re.M):
        rows[m.group(2)] = rows.get(m.group(2), 0) + int(m.group(1))
    listed = pathlib.Path(__file__).resolve().parents[2] / "viewer-configs" / "entity-paths.txt"
    paths = [l.strip() for l in listed.read_text().splitlines() if l.strip() and not l.startswith("#")]
    bad = []
    for p in paths:
        want = 1 if p in STATIC else snapshots
        if rows.get(p) != want:
            bad.append(f"{p}: {rows.get(p)} rows, expected {want}")
    if "Blueprint" not in out or "viewport" not in out:
        bad.append("no embedded blueprint")
    # The cameras of the three 3D views, and a time panel that follows the data (the viewer
    # opens at the last snapshot, not before the band formed).
    eyes = len(re.findall(r"^Chunk\(\S+\) with 1 rows .* - /view/\S+/EyeControls3D - ", out, re.M))
    if eyes != 3:
        bad.append(f"{eyes} 3D views with a camera in the blueprint, expected 3")
    if not re.search(r"- /time_panel - data columns: \[[^\]]*TimePanelBlueprint:play_state", out):
        bad.append("no time panel play state in the blueprint")
    if bad:
        print("recording check failed:\n  " + "\n  ".join(bad))
        return 1
    print(f"{rrd}: verified; {len(paths)} entity paths with the expected rows ({snapshots} snapshots), blueprint embedded (3 cameras, time panel)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
