"""ParaView view of a run's VTK folder (``postproc vtk`` output), saved as a screenshot.

    pvpython workflows/scripts/paraview_view.py results/demo/vtk --out view.png [--time 0.0034]
    xvfb-run -a pvpython workflows/scripts/paraview_view.py ...   # headless (Debian's ParaView
                                                                  # needs an X server: Xvfb)

Without ``--out`` (in ParaView's Python shell, or ``paraview --script=...``) it only sets the
view up. What it draws, at the frame nearest ``--time`` (default 0.0034 s, the demo's KE peak
of crown 1):

* grains: Glyph filter, Glyph Type Sphere with Radius 1 (ParaView's default is 0.5) and
  Theta/Phi resolution 32/16 (round, not octagons), Scale Array ``radius``, Scale Factor 1, Glyph
  Mode All Points; coloured by ``speed`` on a fixed range 0 .. ``--vmax`` m/s (default 5; faster
  grains in the above-range colour), translucent (opacity 0.35) so that the chains show;
* the strong force network: Threshold on the cell array ``class`` between 1 and 1, lines
  coloured by ``fn`` [N], drawn as tubes and lifted above the spheres (Transform, z + 0.5 m:
  the lines join centres at z = 0, inside the spheres); the weak network thin and grey;
* the projectile: Threshold on ``type`` between 2 and 2, an opaque red sphere with the label
  "projectile"; its contacts (``class`` = -1) in red;
* the crowns (grey outlines) and the walls (black), the time in the corner; 2D camera from +z.
"""

from __future__ import annotations

import argparse
import os
import sys

from paraview.simple import (  # noqa: F401  (pvpython)
    ColorBy,
    CreateView,
    GetColorTransferFunction,
    GetScalarBar,
    Glyph,
    Hide,
    PVDReader,
    Render,
    SaveScreenshot,
    SetActiveView,
    Show,
    Text,
    Threshold,
    Transform,
    XMLPolyDataReader,
)

LIFT = 0.5  #: [m] chains drawn this far above the grain centres (largest grain radius 0.41 m)


def threshold(source, array, kind, lo, hi):
    """A Threshold keeping ``lo <= array <= hi`` (ParaView 5.10+: Lower/Upper, Between)."""
    t = Threshold(Input=source)
    t.Scalars = [kind, array]
    t.LowerThreshold, t.UpperThreshold = lo, hi
    t.ThresholdMethod = "Between"
    return t


def spheres(source, sphere_radius=1.0):
    g = Glyph(Input=source, GlyphType="Sphere")
    g.OrientationArray = ["POINTS", "No orientation array"]
    g.ScaleArray = ["POINTS", "radius"]
    g.ScaleFactor = 1.0
    g.GlyphMode = "All Points"
    g.GlyphType.Radius = sphere_radius
    g.GlyphType.ThetaResolution = 32
    g.GlyphType.PhiResolution = 16
    return g


def lifted(source):
    t = Transform(Input=source)
    t.Transform = "Transform"
    t.Transform.Translate = [0.0, 0.0, LIFT]
    return t


def build_view(vtk_dir, time=0.0034, vmax=5.0, width=1400, height=800):
    particles = PVDReader(FileName=os.path.join(vtk_dir, "particles.pvd"))
    contacts = PVDReader(FileName=os.path.join(vtk_dir, "contacts.pvd"))
    times = list(particles.TimestepValues) or [0.0]
    t_show = min(times, key=lambda t: abs(t - time))

    view = CreateView("RenderView")
    SetActiveView(view)
    view.ViewSize = [width, height]
    view.ViewTime = t_show
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView 5.11: the background is the palette's unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.OrientationAxesVisibility = 0
    view.EnableRenderOnInteraction = 0

    grains = spheres(threshold(particles, "type", "POINTS", 1, 1))
    gd = Show(grains, view)
    ColorBy(gd, ("POINTS", "speed"))
    lut = GetColorTransferFunction("speed")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    lut.RescaleTransferFunction(0.0, vmax)
    lut.AutomaticRescaleRangeMode = "Never"
    lut.UseAboveRangeColor = 1
    lut.AboveRangeColor = [1.0, 0.55, 0.0]
    gd.Opacity = 0.35
    bar = GetScalarBar(lut, view)
    bar.Title = "grain speed (m/s)"
    bar.ComponentTitle = f"(> {vmax:g}: orange)"
    bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]
    bar.RangeLabelFormat = "%-#.1f"
    bar.WindowLocation = "Any Location"
    bar.Position = [0.89, 0.1]
    gd.SetScalarBarVisibility(view, True)

    weak = lifted(threshold(contacts, "class", "CELLS", 0, 0))
    wd = Show(weak, view)
    wd.ColorArrayName = [None, '']
    wd.AmbientColor = wd.DiffuseColor = [0.55, 0.55, 0.55]
    wd.LineWidth = 1.0

    strong = lifted(threshold(contacts, "class", "CELLS", 1, 1))
    sd = Show(strong, view)
    ColorBy(sd, ("CELLS", "fn"))
    fn_lut = GetColorTransferFunction("fn")
    fn_lut.ApplyPreset("Inferno (matplotlib)", True)
    sd.LineWidth = 4.0
    sd.RenderLinesAsTubes = 1
    fn_bar = GetScalarBar(fn_lut, view)
    fn_bar.Title = "strong chains Fn (N)"
    fn_bar.ComponentTitle = ""
    fn_bar.TitleColor = fn_bar.LabelColor = [0.0, 0.0, 0.0]
    fn_bar.WindowLocation = "Any Location"
    fn_bar.Position = [0.02, 0.1]
    sd.SetScalarBarVisibility(view, True)

    proj_contacts = lifted(threshold(contacts, "class", "CELLS", -1, -1))
    pcd = Show(proj_contacts, view)
    pcd.ColorArrayName = [None, '']
    pcd.AmbientColor = pcd.DiffuseColor = [0.85, 0.0, 0.0]
    pcd.LineWidth = 4.0
    pcd.RenderLinesAsTubes = 1

    projectile = spheres(threshold(particles, "type", "POINTS", 2, 2))
    pd_ = Show(projectile, view)
    pd_.ColorArrayName = [None, '']
    pd_.AmbientColor = pd_.DiffuseColor = [0.85, 0.0, 0.0]
    pd_.Opacity = 1.0

    for name, colour in (("crowns.vtp", [0.6, 0.6, 0.6]), ("walls.vtp", [0.0, 0.0, 0.0])):
        path = os.path.join(vtk_dir, name)
        if os.path.isfile(path):
            d = Show(XMLPolyDataReader(FileName=[path]), view)
            d.ColorArrayName = [None, '']
            d.AmbientColor = d.DiffuseColor = colour
            d.LineWidth = 1.5 if name == "walls.vtp" else 1.0

    label = Text(Text=f"t = {t_show * 1e3:.2f} ms   red: projectile and its contacts;"
                      f" lines lifted {LIFT:g} m above the translucent grains")
    ld = Show(label, view)
    ld.Color = [0.0, 0.0, 0.0]
    ld.FontSize = 14
    ld.WindowLocation = "Upper Left Corner"

    view.InteractionMode = "2D"
    view.CameraParallelProjection = 1
    view.ResetCamera(False)
    cam = view.GetActiveCamera()
    fp = cam.GetFocalPoint()
    cam.SetPosition(fp[0], fp[1], fp[2] + 100.0)
    cam.SetViewUp(0.0, 1.0, 0.0)
    view.ResetCamera(False)
    Render(view)
    return view, t_show


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("vtk_dir", help="a run's vtk folder (particles.pvd, contacts.pvd, ...)")
    parser.add_argument("--out", help="PNG screenshot to save")
    parser.add_argument("--time", type=float, default=0.0034, help="[s] frame nearest this time")
    parser.add_argument("--vmax", type=float, default=5.0, help="[m/s] top of the speed colour range")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=800)
    args = parser.parse_args(argv)
    view, t_show = build_view(args.vtk_dir, args.time, args.vmax, args.width, args.height)
    if args.out:
        SaveScreenshot(args.out, view, ImageResolution=[args.width, args.height])
        print(f"wrote {args.out} (t = {t_show:g} s)")
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    # Debian's ParaView under Xvfb fails in its OpenGL teardown (GLXBadContext) after the
    # screenshot is written: leave without it
    os._exit(code)
