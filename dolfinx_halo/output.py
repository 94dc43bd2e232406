"""Files a run writes: XDMF/HDF5 field series, summary.json, profile.csv, and
the schedules that decide when.

Observers here are called by the run driver's strategies after every step as
``obs(model, state)`` (a :class:`dolfinx_halo.driver.RunState`: t, step, dt,
final); each owns an :class:`OutputSchedule`, so the loop never decides what
is written.
"""

import csv
import json
import os

import numpy as np
from dolfinx import fem, io

from .compat import function_space


class OutputSchedule:
    """Due at every multiple of ``interval`` after ``t0`` (never, if interval is
    None), so a resumed run keeps the times of an uninterrupted one."""

    def __init__(self, interval=None, t0=0.0):
        self.interval = interval
        self._next = (np.floor(t0 / interval + 1e-9) + 1) * interval if interval else np.inf

    def due(self, t):
        eps = 1e-9 * max(1.0, abs(t))
        if t < self._next - eps:
            return False
        while self._next <= t + eps:
            self._next += self.interval
        return True


class FieldSeries:
    """XDMF/HDF5 time series of A, e and V as P1 fields for ParaView
    (interpolated to P1 when the solution spaces are of higher degree):
    dolfinx's fields.xdmf (one block per field) and, after every frame, the
    index :func:`paraview_index` (paraview.xdmf: one dataset per time with
    every field on the mesh, in double precision, R named on radial runs)
    over the same fields.h5.

    Crash safety: the file is open only while a frame is written (opened in
    append mode, closed after it: 1.6 ms a frame here), so a run killed at any
    other moment leaves a valid series of the frames written so far; a resumed
    run writes a new segment (:func:`series_segment`) and never reopens the
    file of the run that was killed."""

    def __init__(self, model, path, schedule, t0=0.0, initial=True):
        """Creates ``path`` with the mesh and writes the state at t0 (unless
        ``initial`` is False: a steady solve writes only its answer)."""
        self.model, self.path, self.schedule = model, path, schedule
        mesh = model.mesh
        shape = model.geometry.velocity_shape(mesh)
        self.P1, self.P1v = function_space(mesh, 1), function_space(mesh, 1, shape)
        self.out = {
            "A": fem.Function(self.P1, name="A"),
            "e": fem.Function(self.P1, name="e"),
            "V": fem.Function(self.P1v, name="V"),
        }
        self.last_t = None
        with io.XDMFFile(mesh.comm, path, "w") as f:
            f.write_mesh(mesh)
        if initial:
            self.write(t0)

    def write(self, t):
        for target in self.out.values():
            target.interpolate(getattr(self.model, target.name))
        with io.XDMFFile(self.model.mesh.comm, self.path, "a") as f:
            for target in self.out.values():
                f.write_function(target, t)
        if self.model.comm.rank == 0:
            paraview_index(self.path, radial=self.model.geometry.radial)
        self.last_t = t

    def __call__(self, model, state):
        if state.final:
            if self.last_t is None or not np.isclose(self.last_t, state.t):
                self.write(state.t)
        elif self.schedule.due(state.t):
            self.write(state.t)


#: what the numbers of a run are (ParaView shows it as the dataset's field data)
UNITS = ("nondimensional: lengths in droplet radii, times in 1 / lambda (strain relaxation times), "
         "A in units of the boundary density, V in radii x lambda")


def paraview_index(path, radial=False):
    """Write PATH's ParaView index (fields.xdmf -> paraview.xdmf,
    fields_partN.xdmf -> paraview_partN.xdmf) from the XDMF dolfinx wrote:
    one temporal collection whose grids hold A, e and V (and R, the radial
    coordinate, on a radial run) on the one mesh, every float marked double
    precision, no XInclude (ParaView's readers then give one dataset per time:
    PlotOverLine, Calculator and Glyph work on it). Returns the index's path."""
    import copy
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    domain = root.find("Domain")
    mesh = next(g for g in domain.findall("Grid") if g.get("GridType") == "Uniform")
    topology, geometry = mesh.find("Topology"), mesh.find("Geometry")
    frames = {}  # time string -> [Attribute]
    for collection in domain.findall("Grid"):
        if collection.get("GridType") != "Collection":
            continue
        for grid in collection.findall("Grid"):
            frames.setdefault(grid.find("Time").get("Value"), []).append(grid.find("Attribute"))
    out = ET.Element("Xdmf", Version="3.0")
    out_domain = ET.SubElement(out, "Domain")
    series = ET.SubElement(out_domain, "Grid", Name="fields", GridType="Collection", CollectionType="Temporal")
    ET.SubElement(series, "Information", Name="units", Value=UNITS)
    for time_value, attributes in sorted(frames.items(), key=lambda kv: float(kv[0])):
        grid = ET.SubElement(series, "Grid", Name=f"T={time_value}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=time_value)
        grid.append(copy.deepcopy(topology))
        grid.append(copy.deepcopy(geometry))
        for attribute in attributes:
            grid.append(copy.deepcopy(attribute))
        if radial:
            grid.append(_radial_coordinate(geometry))
    for item in out.iter("DataItem"):
        if item.get("NumberType", "Float") == "Float" and item.get("Format") == "HDF":
            item.set("NumberType", "Float")
            item.set("Precision", "8")
    folder, name = os.path.split(path)
    target = os.path.join(folder, name.replace("fields", "paraview", 1))
    ET.indent(out)
    ET.ElementTree(out).write(target + ".tmp", xml_declaration=True, encoding="utf-8")
    os.replace(target + ".tmp", target)
    return target


def _radial_coordinate(geometry):
    """Attribute R: the first column of the (interval) mesh's geometry, by a hyperslab."""
    import copy
    import xml.etree.ElementTree as ET

    data = geometry.find("DataItem")
    n, columns = (int(v) for v in data.get("Dimensions").split())
    attribute = ET.Element("Attribute", Name="R", AttributeType="Scalar", Center="Node")
    slab = ET.SubElement(attribute, "DataItem", ItemType="HyperSlab", Dimensions=f"{n} 1", Type="HyperSlab")
    ET.SubElement(slab, "DataItem", Dimensions="3 2", Format="XML").text = f"0 0 1 1 {n} 1"
    slab.append(copy.deepcopy(data))
    return attribute


def series_segment(folder, comm, first=False):
    """Path of a run's next field series: fields.xdmf for its first segment
    (``first``), else the first free fields_partN.xdmf (N = 2, 3, ...): each
    resumed segment gets a file of its own (ParaView opens them together)."""
    path = None
    if comm.rank == 0:
        path = os.path.join(folder, "fields.xdmf")
        n = 2
        while not first and os.path.exists(path):
            path = os.path.join(folder, f"fields_part{n}.xdmf")
            n += 1
    return comm.bcast(path, root=0)


class FrameWriter:
    """PNG images of A on a 2D mesh at the given times, at the start (unless
    ``at_start`` is False) and at the end (files A_T<time>.png; the last one
    A_steady.png when it would repeat a name, as a steady solve's does, or
    ``final_name``); ``paths`` lists what was written (rank 0). A frame costs
    about 0.4 s of matplotlib at 16k triangles: the field is gathered when a
    frame is due, and the images are drawn at the end of the run, shared out
    among the ranks (on rank 0 alone the 2-rank demo_merge waited for them)."""

    def __init__(self, folder, times=(), title="", vmax=None, at_start=True, final_name=None):
        self.folder, self.times, self.title, self.vmax = folder, sorted(times), title, vmax
        self.at_start, self.final_name = at_start, final_name
        self.paths = []
        self._jobs = []  # (path, coords, values, title), rank 0
        self._next = 0

    def write(self, model, t, name=None):
        from .evaluation import gather_triangles

        coords, values = gather_triangles(model.A)
        if model.comm.rank == 0:
            path = os.path.join(self.folder, name or f"A_T{t:08.3f}.png")
            if path in self.paths:  # a steady solve ends at the time it started
                path = os.path.join(self.folder, "A_steady.png")
            self._jobs.append((path, coords, values, f"{self.title}  T = {t:.3g}"))
            self.paths.append(path)

    def draw(self, comm):
        """Draw the gathered frames, dealt to the ranks in turn (collective)."""
        from .plotting import plot_triangle_field

        jobs = comm.scatter([self._jobs[r::comm.size] for r in range(comm.size)] if comm.rank == 0 else None,
                            root=0)
        for path, coords, values, title in jobs:
            plot_triangle_field(coords, values, path, title, "F-actin density A", vmin=0.0, vmax=self.vmax)
        self._jobs = []
        comm.barrier()

    def _passed(self, t):
        """Move past every frame time up to t; True if any was due."""
        n = self._next
        while self._next < len(self.times) and self.times[self._next] <= t + 1e-9:
            self._next += 1
        return self._next > n

    def start(self, model, state):
        self._passed(state.t)
        if self.at_start:
            self.write(model, state.t)

    def __call__(self, model, state):
        if state.final:
            self.write(model, state.t, self.final_name)
            self.draw(model.comm)
        elif self._passed(state.t):
            self.write(model, state.t)


def write_json(path, data, comm):
    """Write ``data`` as JSON from rank 0, atomically (temporary file + rename)."""
    if comm.rank == 0:
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(_strict(data), f, indent=2, sort_keys=True, default=_json_default, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    comm.barrier()


def json_line(data):
    """``data`` as one line of strict JSON (non-finite numbers as null)."""
    return json.dumps(_strict(data), default=_json_default, allow_nan=False)


def write_csv(path, columns, comm):
    """Write a dict of equal-length columns as CSV from rank 0."""
    if comm.rank == 0:
        names = list(columns)
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in zip(*(columns[n] for n in names)):
                writer.writerow([f"{v:.17g}" for v in row])
    comm.barrier()


def read_csv(path):
    """Columns of a CSV written by :func:`write_csv`, as numpy arrays."""
    with open(path) as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def _strict(value):
    """Strict JSON: a non-finite number becomes null (JSON has no inf or NaN)."""
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, (float, np.floating)) and not np.isfinite(value):
        return None
    return value


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")
