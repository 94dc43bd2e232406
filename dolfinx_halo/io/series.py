"""The field series a run writes for ParaView (XDMF/HDF5), and the schedule
that decides when. Observers here are called after every step as
``obs(model, state)`` (a :class:`dolfinx_halo.driver.RunState`); each owns
an :class:`OutputSchedule`, so the loop never decides what is written.
"""

import copy
import os
import xml.etree.ElementTree as ET

import numpy as np
from dolfinx import fem, io

from ..compat import function_space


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
            paraview_index(self.path, self.model.geometry.coordinate_field)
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


def paraview_index(path, coordinate_field=None, notes=None):
    """Write PATH's ParaView index (fields.xdmf -> paraview.xdmf,
    fields_partN.xdmf -> paraview_partN.xdmf) from the XDMF dolfinx wrote:
    one temporal collection whose grids hold A, e and V (and, named
    ``coordinate_field``, the mesh's first coordinate: R on a radial run) on
    the one mesh, every float marked double precision, no XInclude (ParaView's
    readers then give one dataset per time: PlotOverLine, Calculator and Glyph
    work on it); ``notes`` {name: text} become Information elements (shown as
    field data). Returns the index's path."""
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
    for name, text in (notes or {}).items():
        ET.SubElement(series, "Information", Name=name, Value=text)
    for time_value, attributes in sorted(frames.items(), key=lambda kv: float(kv[0])):
        grid = ET.SubElement(series, "Grid", Name=f"T={time_value}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=time_value)
        grid.append(copy.deepcopy(topology))
        grid.append(copy.deepcopy(geometry))
        for attribute in attributes:
            grid.append(copy.deepcopy(attribute))
        if coordinate_field:
            grid.append(_coordinate(geometry, coordinate_field))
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


def _coordinate(geometry, name):
    """Attribute ``name``: the first column of the mesh's geometry, by a hyperslab."""
    data = geometry.find("DataItem")
    n, columns = (int(v) for v in data.get("Dimensions").split())
    attribute = ET.Element("Attribute", Name=name, AttributeType="Scalar", Center="Node")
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


