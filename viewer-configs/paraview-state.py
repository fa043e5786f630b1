"""ParaView state for the files of `analyze vtk` (a folder with particles.pvd, contacts.pvd and
walls.vtp).

    analyze vtk run.mcap --out vtk/
    pvbatch viewer-configs/paraview-state.py vtk/ --screenshot band.png          # a picture
    pvpython viewer-configs/paraview-state.py vtk/ --screenshot band.png         # the same
    xvfb-run -a pvbatch viewer-configs/paraview-state.py vtk/ --screenshot band.png   # no display
    SHEARCELL_VTK=vtk/ paraview --dr --script=viewer-configs/paraview-state.py   # the GUI

Two linked 3D views of one snapshot (default: the last): on the left the particles as spheres of
their radius (Point Gaussian representation, `radius_m` as the scale array) coloured by
`omega_over_Omega` (viridis, 0..1: the static inner part dark, the rotating outer part
yellow, the shear band between); on the right the strong force network, the contacts with
f* = |f_n|/<|f_n|> above --strong (default 1.5; a Threshold on `f_star`) as tubes coloured by
f*, over the particles drawn small and faint. Both show the walls translucent, the rotating
parts (`rotating` = 1) orange, the static ones grey. The time steps of the .pvd series stay
available in the GUI's animation controls.

Options: --time T (the snapshot nearest to T s), --strong F, --size WxH (pixels of the
screenshot), --screenshot FILE (PNG; without it, pvbatch/pvpython only build the pipeline).
Written for ParaView 5.11 (Debian 12's package); the Threshold falls back to the ThresholdRange
property of ParaView before 5.10.
"""
import argparse
import math
import os
import sys

from paraview.simple import (
    AddCameraLink,
    ColorBy,
    CreateLayout,
    CreateView,
    ExtractSurface,
    GetActiveView,
    GetAnimationScene,
    GetColorTransferFunction,
    GetLayout,
    GetScalarBar,
    PVDReader,
    Render,
    SaveScreenshot,
    Show,
    Text,
    Threshold,
    Tube,
    XMLPolyDataReader,
)


def parse_args():
    p = argparse.ArgumentParser(description="ParaView state for analyze vtk folders")
    p.add_argument("folder", nargs="?", default=os.environ.get("SHEARCELL_VTK", "."))
    p.add_argument("--time", type=float, default=None, help="snapshot nearest to this time [s] (default: last)")
    p.add_argument("--strong", type=float, default=1.5, help="strong network: f* above this (default 1.5)")
    p.add_argument("--size", default="1800x800", help="screenshot size WxH in pixels")
    p.add_argument("--screenshot", default=None, help="save the layout as this PNG")
    # The GUI's --script passes no arguments of ours; ignore what is not ours.
    args, _ = p.parse_known_args(sys.argv[1:])
    return args


def times_of(reader):
    t = reader.TimestepValues
    if t is None:
        return []
    return list(t) if hasattr(t, "__len__") else [t]


def wall_lut():
    lut = GetColorTransferFunction("rotating")
    lut.RGBPoints = [0.0, 0.62, 0.62, 0.62, 1.0, 1.0, 0.55, 0.15]
    lut.ColorSpace = "RGB"
    lut.NumberOfTableValues = 2
    lut.RescaleTransferFunction(0.0, 1.0)
    return lut


def show_walls(walls, view):
    d = Show(walls, view)
    ColorBy(d, ("CELLS", "rotating"))
    d.LookupTable = wall_lut()
    d.SetScalarBarVisibility(view, False)
    d.Opacity = 0.22
    return d


def spheres(source, view, scale=1.0):
    d = Show(source, view)
    d.SetRepresentationType("Point Gaussian")
    d.ShaderPreset = "Sphere"
    d.ScaleByArray = 1
    d.SetScaleArray = ["POINTS", "radius_m"]
    d.UseScaleFunction = 0
    d.GaussianRadius = scale
    return d


def style_view(v, size=None):
    if size is not None:
        v.ViewSize = size
    if hasattr(v, "UseColorPaletteForBackground"):
        v.UseColorPaletteForBackground = 0
    v.Background = [1.0, 1.0, 1.0]
    v.OrientationAxesVisibility = 1
    return v


def label(view, text, where="Upper Left Corner"):
    t = Text(Text=text)
    d = Show(t, view)
    d.WindowLocation = where
    d.FontSize = 22
    d.Color = [0.1, 0.1, 0.1]
    return t


def _sub(a, b):
    return [x - y for x, y in zip(a, b)]


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _unit(a):
    n = math.sqrt(_dot(a, a))
    return [x / n for x in a]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def place_camera(view, bounds, width, height, fill=0.95):
    """Look at the cell's φ = 0 face (the sector's cut) from outside and a little from above, r
    to the right and z up, so the band's (r, z) section on that face and the free surface are
    both in sight; the walls' box is centred in the view and fills `fill` of it."""
    x0, x1, y0, y1, z0, z1 = bounds
    focal = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]
    size = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
    mid = math.atan2(focal[1], focal[0])
    azimuth, elevation = mid - math.radians(104.0), math.radians(24.0)
    out = [math.cos(azimuth) * math.cos(elevation), math.sin(azimuth) * math.cos(elevation), math.sin(elevation)]
    position = [f + 2.5 * size * d for f, d in zip(focal, out)]
    corners = [[(x0, x1)[i & 1], (y0, y1)[i >> 1 & 1], (z0, z1)[i >> 2 & 1]] for i in range(8)]
    cam = view.GetActiveCamera()
    half_v = math.tan(math.radians(cam.GetViewAngle()) / 2)
    half_h = half_v * width / height
    # Turn towards the middle of the corners' projection, then move along the view direction
    # until they fill the view; a few rounds converge.
    for _ in range(6):
        d = _unit(_sub(focal, position))
        right = _unit(_cross(d, [0.0, 0.0, 1.0]))
        up = _cross(right, d)
        xs, ys = [], []
        for c in corners:
            v = _sub(c, position)
            depth = _dot(v, d)
            xs.append(_dot(v, right) / depth)
            ys.append(_dot(v, up) / depth)
        cx, cy = 0.5 * (max(xs) + min(xs)), 0.5 * (max(ys) + min(ys))
        spread = max((max(xs) - min(xs)) / (2 * half_h), (max(ys) - min(ys)) / (2 * half_v)) / fill
        dist = math.sqrt(_dot(_sub(focal, position), _sub(focal, position)))
        d = _unit([a + cx * b + cy * c for a, b, c in zip(d, right, up)])
        focal = [p + dist * x for p, x in zip(position, d)]
        # Closer by the spread, about the box centre's depth.
        position = [f - dist * spread * x for f, x in zip(focal, d)]
    cam.SetFocalPoint(*focal)
    cam.SetPosition(*position)
    cam.SetViewUp(0.0, 0.0, 1.0)


def main():
    args = parse_args()
    folder = os.path.abspath(args.folder)
    width, height = (int(x) for x in args.size.lower().split("x"))
    path = lambda name: os.path.join(folder, name)  # noqa: E731
    if not os.path.isfile(path("particles.pvd")):
        sys.exit(f"paraview-state.py: no particles.pvd in {folder} (make it with `analyze vtk LOG --out DIR`)")

    particles = PVDReader(registrationName="particles", FileName=path("particles.pvd"))
    contacts = (
        PVDReader(registrationName="contacts", FileName=path("contacts.pvd"))
        if os.path.isfile(path("contacts.pvd"))
        else None
    )
    walls = XMLPolyDataReader(registrationName="walls", FileName=[path("walls.vtp")])

    times = times_of(particles)
    t = times[-1] if times else 0.0
    if args.time is not None and times:
        t = min(times, key=lambda x: abs(x - args.time))
    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = t

    # Two views side by side: in the GUI the active view and a new one beside it in its layout;
    # in pvbatch/pvpython a new layout of two new views.
    half = width // 2
    active = GetActiveView()
    layout = GetLayout(active) if active is not None else None
    if layout is None:
        layout = CreateLayout("shearcell")
        left = style_view(CreateView("RenderView"), [half, height])
        layout.AssignView(0, left)
    else:
        left = style_view(active)
    cell = layout.GetViewLocation(left)
    layout.SplitHorizontal(cell, 0.5)
    right = style_view(CreateView("RenderView"), [width - half, height])
    layout.AssignView(2 * cell + 2, right)
    for v in (left, right):
        v.ViewTime = t

    # Left: the particles, coloured by ω/Ω.
    show_walls(walls, left)
    pd = spheres(particles, left)
    particles.UpdatePipeline(t)
    if "omega_over_Omega" in particles.PointData.keys():
        ColorBy(pd, ("POINTS", "omega_over_Omega"))
        lut = GetColorTransferFunction("omega_over_Omega")
        lut.ApplyPreset("Viridis (matplotlib)", True)
        if hasattr(lut, "AutomaticRescaleRangeMode"):
            lut.AutomaticRescaleRangeMode = "Never"
        lut.RescaleTransferFunction(0.0, 1.0)
        pd.SetScalarBarVisibility(left, True)
        bar = GetScalarBar(lut, left)
        bar.Title = "omega/Omega"
        bar.ComponentTitle = ""
        bar.RangeLabelFormat = "%.1f"
        bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
        label(left, f"particles, t = {t:.3f} s")
    else:  # not a split-bottom scene: no drive to compare with
        pd.ColorArrayName = ["POINTS", ""]
        pd.AmbientColor = pd.DiffuseColor = [0.3, 0.45, 0.7]
        label(left, f"particles, t = {t:.3f} s (no omega_over_Omega)")

    # Right: the strong network as tubes over faint, small particles.
    show_walls(walls, right)
    faint = spheres(particles, right, scale=0.35)
    faint.ColorArrayName = ["POINTS", ""]
    faint.AmbientColor = faint.DiffuseColor = [0.55, 0.55, 0.6]
    faint.Opacity = 0.35
    if contacts is not None:
        strong = Threshold(registrationName="strong network", Input=contacts)
        strong.Scalars = ["CELLS", "f_star"]
        if hasattr(strong, "ThresholdMethod"):
            strong.ThresholdMethod = "Above Upper Threshold"
            strong.UpperThreshold = args.strong
        else:  # ParaView < 5.10
            strong.ThresholdRange = [args.strong, 1e30]
        surface = ExtractSurface(registrationName="strong lines", Input=strong)
        tubes = Tube(registrationName="strong tubes", Input=surface)
        r = particles.PointData["radius_m"].GetRange()
        tubes.Radius = 0.15 * 0.5 * (r[0] + r[1])
        tubes.NumberofSides = 10
        td = Show(tubes, right)
        ColorBy(td, ("CELLS", "f_star"))
        flut = GetColorTransferFunction("f_star")
        flut.ApplyPreset("Inferno (matplotlib)", True)
        if hasattr(flut, "AutomaticRescaleRangeMode"):
            flut.AutomaticRescaleRangeMode = "Never"
        flut.RescaleTransferFunction(args.strong, max(4.0, args.strong + 1.0))
        td.SetScalarBarVisibility(right, True)
        fbar = GetScalarBar(flut, right)
        fbar.Title = "f*"
        fbar.ComponentTitle = ""
        fbar.RangeLabelFormat = "%.1f"
        fbar.TitleColor = fbar.LabelColor = [0.1, 0.1, 0.1]
    label(right, f"strong network, f* > {args.strong:g}")

    # A view's first render resets its camera: render first, then place the camera.
    Render(left)
    Render(right)
    # Frame the walls and the particles (a box scene's floor alone is flat).
    walls.UpdatePipeline()
    boxes = [particles.GetDataInformation().GetBounds()]
    if walls.GetDataInformation().GetNumberOfPoints() > 0:
        boxes.append(walls.GetDataInformation().GetBounds())
    bounds = [f(b[k] for b in boxes) for k in range(6) for f in [(min, max)[k % 2]]]
    for v in (left, right):
        place_camera(v, bounds, *v.ViewSize)
    AddCameraLink(left, right, "shearcell cameras")
    Render(left)
    Render(right)
    if args.screenshot:
        SaveScreenshot(args.screenshot, layout, SaveAllViews=1, ImageResolution=[width, height])
        print(f"paraview-state.py: wrote {args.screenshot} ({width}x{height}, t = {t} s)")


main()
