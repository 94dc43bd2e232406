"""Render a dolfinx_halo run folder with ParaView (pvpython / pvbatch):

    paraview/render.sh RUN_FOLDER [OUT_DIR]     (pvbatch under a virtual X server)
    pvbatch paraview/render_run.py RUN_FOLDER [OUT_DIR]   (with a display)

Reads RUN_FOLDER/paraview.xdmf (one dataset per time: A, e, V and, on a
radial run, R on one mesh) at its last time and writes into OUT_DIR (default
RUN_FOLDER): A.png (A coloured on the mesh), A_line.csv and A_line.png (A, e
and V along the line from the centre to the edge, by PlotOverLine on the
reader's output: on a radial run that line is R in [0, 1]). Numbers are
nondimensional (lengths in droplet radii, see the README).
"""

import os
import sys

from paraview.simple import (ColorBy, CreateView, PlotOverLine, ResetCamera, SaveData, SaveScreenshot, Show,
                             Xdmf3ReaderT)

folder = sys.argv[1]
out = sys.argv[2] if len(sys.argv) > 2 else folder
os.makedirs(out, exist_ok=True)
reader = Xdmf3ReaderT(registrationName="run", FileName=[os.path.join(folder, "paraview.xdmf")])
reader.UpdatePipelineInformation()
times = list(reader.TimestepValues) if reader.TimestepValues else [0.0]
last = times[-1]
reader.UpdatePipeline(last)

view = CreateView("RenderView")
view.ViewSize = [800, 600]
view.ViewTime = last
display = Show(reader, view)
ColorBy(display, ("POINTS", "A"))
display.RescaleTransferFunctionToDataRange(True, False)
display.SetScalarBarVisibility(view, True)
ResetCamera(view)
SaveScreenshot(os.path.join(out, "A.png"), view)

xmin, xmax, ymin, ymax, zmin, zmax = reader.GetDataInformation().GetBounds()
centre = [0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.5 * (zmin + zmax)]
if ymax - ymin == 0 and zmax - zmin == 0:  # radial: the mesh is the line R in [R_min, 1] itself
    # a graded mesh starts at R_min = 1e-4 with cells of 3e-6: ParaView 5.13's probe finds no cell at
    # the end point itself (A = nan there), so the line starts a hair inside it
    centre = [xmin + 1e-7 * (xmax - xmin), 0.0, 0.0]
line = PlotOverLine(registrationName="centre to edge", Input=reader)
line.Point1, line.Point2 = centre, [xmax, centre[1], centre[2]]
line.UpdatePipeline(last)
SaveData(os.path.join(out, "A_line.csv"), proxy=line, PointDataArrays=["A", "e", "V", "arc_length"])
chart = CreateView("XYChartView")
chart.ViewSize = [800, 500]
chart.ViewTime = last
plot = Show(line, chart)
plot.XArrayName = "arc_length"
plot.SeriesVisibility = ["A"]
chart.LeftAxisTitle = "A"
chart.BottomAxisTitle = "distance from the centre (droplet radii)"
SaveScreenshot(os.path.join(out, "A_line.png"), chart)
print(f"render_run: {folder} at T = {last:g}: A.png, A_line.csv, A_line.png in {out}")
