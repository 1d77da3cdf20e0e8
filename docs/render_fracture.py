"""The standard view of a cpm fracture run, rendered by ParaView to PNG.

Particles coloured by von Mises stress with a fixed range, the crack
segments drawn as lines on top, both warped by the displacement, the time
in the corner.

Usage (ParaView's Python; headless under Xvfb):
    xvfb-run -a pvpython docs/render_fracture.py OUT_DIR PNG [options]

    OUT_DIR            a cpm output folder (particles.pvd, and cracks.pvd
                       for a fracture scene)
    PNG                the image to write
    --time T           simulated time [s] to show (default: the last
                       snapshot; the nearest snapshot at or before T)
    --range LO HI      von Mises colour range [Pa] (default 0 1.5e9)
    --warp S           displacement scale factor (default 0: reference
                       configuration; ~20 shows the Kalthoff opening)
    --size W H         image size in pixels (default 1200 1000)

Installs with `apt-get install -y paraview python3-paraview xvfb`.
"""
import argparse
import os
import sys

from paraview.simple import (  # noqa: E402  (pvpython only)
    Calculator,
    ColorBy,
    GetActiveViewOrCreate,
    GetAnimationScene,
    GetColorTransferFunction,
    GetScalarBar,
    PVDReader,
    Render,
    SaveScreenshot,
    Show,
    Text,
    WarpByVector,
)


def warped(source, scale):
    """`source` moved by `scale` times its point field `displacement`."""
    if scale == 0.0:
        return source
    w = WarpByVector(Input=source)
    w.Vectors = ["POINTS", "displacement"]
    w.ScaleFactor = scale
    return w


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("png")
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--range", type=float, nargs=2, default=[0.0, 1.5e9])
    ap.add_argument("--warp", type=float, default=0.0)
    ap.add_argument("--size", type=int, nargs=2, default=[1200, 1000])
    a = ap.parse_args()

    particles_pvd = os.path.join(a.out_dir, "particles.pvd")
    cracks_pvd = os.path.join(a.out_dir, "cracks.pvd")
    if not os.path.isfile(particles_pvd):
        sys.exit("render_fracture.py: %s: no particles.pvd (not a cpm output folder?)" % a.out_dir)

    particles = PVDReader(FileName=particles_pvd)
    times = list(particles.TimestepValues) if particles.TimestepValues else [0.0]
    if a.time is None:
        t = times[-1]
    else:
        before = [x for x in times if x <= a.time * (1 + 1e-9)]
        t = before[-1] if before else times[0]

    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = t

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = a.size
    view.ViewTime = t
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 0
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    # von Mises of the plane-strain Cauchy stress (row-major 3x3 tensor).
    vm = Calculator(Input=particles)
    vm.ResultArrayName = "von_mises"
    vm.Function = (
        "sqrt(0.5*((stress_0-stress_4)^2+(stress_4-stress_8)^2+(stress_8-stress_0)^2)"
        "+3*stress_1^2)"
    )
    d = Show(warped(vm, a.warp), view)
    d.SetRepresentationType("Points")
    d.PointSize = 4.0
    d.RenderPointsAsSpheres = 1
    ColorBy(d, ("POINTS", "von_mises"))
    lut = GetColorTransferFunction("von_mises")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    lut.RescaleTransferFunction(a.range[0], a.range[1])
    lut.AutomaticRescaleRangeMode = "Never"
    bar = GetScalarBar(lut, view)
    bar.Title = "von Mises [Pa]"
    bar.ComponentTitle = ""
    bar.TitleColor = [0, 0, 0]
    bar.LabelColor = [0, 0, 0]
    bar.RangeLabelFormat = "%-#.2e"
    d.SetScalarBarVisibility(view, True)

    if os.path.isfile(cracks_pvd):
        cracks = PVDReader(FileName=cracks_pvd)
        c = Show(warped(cracks, a.warp), view)
        c.SetRepresentationType("Wireframe")
        c.ColorArrayName = ["POINTS", ""]
        c.AmbientColor = [0.85, 0.1, 0.1]
        c.DiffuseColor = [0.85, 0.1, 0.1]
        c.LineWidth = 3.0
        c.RenderLinesAsTubes = 1

    label = Text(Text="t = %.2f us" % (t * 1e6))
    ld = Show(label, view)
    ld.WindowLocation = "Upper Left Corner"
    ld.FontSize = 22
    ld.Color = [0, 0, 0]

    view.InteractionMode = "2D"
    view.ResetCamera()
    Render(view)
    SaveScreenshot(a.png, view, ImageResolution=a.size)
    print("render_fracture.py: %s at t = %.6g s -> %s" % (a.out_dir, t, a.png))


if __name__ == "__main__":
    main()
