"""Checks a headless screenshot of an `analyze rerun` recording (tests/rerun/check.sh): the 3D
view of the cell, the upper left of the embedded layout, must show particles coloured by
omega/Omega on the views' light grey background, not a blank or black frame.

In that region (as a fraction of the image: x 2-58 %, y 7-63 %, inside the view at any window
size, since the layout's shares are fixed), it asks for
- enough pixels that are not the background (particles, walls): at least 10 %;
- enough distinct colours among them (quantised to 16 levels per channel): at least 60;
- both ends of viridis, the static inner part (dark purple) and the rotating outer part
  (yellow): at least 1 % of the region each.
On the check's recording (demo cell, 0.2 s of shearing) it measured 33 %, 455 colours, 14 %
purple and 9 % yellow (rerun-sdk 0.36.3, Mesa lavapipe, 2026-12-21).

Usage: check_shot.py SCREENSHOT.png
"""
import sys

import numpy as np
from PIL import Image

BACKGROUND = np.array([236, 236, 236])


def main() -> int:
    path = sys.argv[1]
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    h, w, _ = img.shape
    region = img[int(0.07 * h) : int(0.63 * h), int(0.02 * w) : int(0.58 * w)].reshape(-1, 3)
    n = len(region)
    fg = region[np.abs(region - BACKGROUND).max(axis=1) > 30]
    colours = len({tuple(c) for c in (fg >> 4).tolist()})
    r, g, b = fg[:, 0], fg[:, 1], fg[:, 2]
    purple = int(((b > g + 20) & (r < 130) & (g < 80)).sum()) / n
    yellow = int(((r > 170) & (g > 150) & (b < 120)).sum()) / n
    stats = f"{len(fg) / n:.1%} not background, {colours} colours, {purple:.1%} purple, {yellow:.1%} yellow"
    bad = []
    if len(fg) / n < 0.10:
        bad.append("too few non-background pixels (blank view?)")
    if colours < 60:
        bad.append("too few distinct colours (no shaded particles?)")
    if purple < 0.01 or yellow < 0.01:
        bad.append("not both ends of the omega/Omega colours (no band?)")
    if bad:
        print(f"screenshot check failed for {path} ({w}x{h}; 3D view: {stats}):\n  " + "\n  ".join(bad))
        return 1
    print(f"{path}: {w}x{h}, 3D view: {stats}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
