"""The XDMF indexes of a field series (see :mod:`dolfinx_halo.io.series`):
built from the grids dolfinx wrote, written by rename, and read back."""

import copy
import os
import xml.etree.ElementTree as ET
from typing import Any
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

#: the xpointer dolfinx gives a function's grid: the file's first mesh grid
MESH_XPOINTER = "xpointer(/Xdmf/Domain/Grid[@GridType='Uniform'][1]/*[self::Topology or self::Geometry])"
XI = "http://www.w3.org/2001/XInclude"
ET.register_namespace("xi", XI)


#: what the numbers of a run are (ParaView shows it as the dataset's field data)
UNITS = ("nondimensional: lengths in droplet radii, times in 1 / lambda (strain relaxation times), "
         "A in units of the boundary density, V in radii x lambda")


class SeriesIndex:
    """Both indexes of a series, kept as text a frame at a time (rank 0), so
    that rewriting them after a frame joins strings instead of serialising a
    tree: fields.xdmf, as dolfinx and meshio read it (the mesh grid, dolfinx's
    read_mesh name 'mesh', then one temporal collection whose grids include
    the mesh and hold every field: meshio's TimeSeriesReader reads them all;
    dolfinx's own writer gives each field a collection, of which meshio reads
    the last), and paraview.xdmf (one temporal collection whose grids hold the
    mesh, A, e and V and, named ``coordinate_field``, the mesh's first
    coordinate: R on a radial run; every float double precision, no XInclude,
    so ParaView 5.11's and 5.13's readers give one dataset per time and
    PlotOverLine, Calculator and Glyph work on it)."""

    def __init__(self, mesh_grid, coordinate_field=None):
        self.mesh = _text(mesh_grid, 2)
        geometry = mesh_grid.find("Geometry")
        self.topology_geometry = _text(mesh_grid.find("Topology"), 4) + _text(geometry, 4)
        self.coordinate = _text(_coordinate(geometry, coordinate_field), 4) if coordinate_field else ""
        self.notes = {}  # name -> text: Information elements of the ParaView index (field data)
        self.dolfinx_frames, self.paraview_frames = [], []

    def __len__(self):
        return len(self.dolfinx_frames)

    def add(self, time_value, attributes) -> None:
        """A frame at ``time_value`` (a string) with its Attribute elements."""
        t = quoteattr(time_value)
        fields = "".join(_text(a, 4) for a in attributes)
        self.dolfinx_frames.append(
            f'      <Grid Name={quoteattr("T=" + time_value)} GridType="Uniform">\n'
            f'        <xi:include xpointer="{MESH_XPOINTER}" />\n        <Time Value={t} />\n{fields}      </Grid>\n')
        self.paraview_frames.append(
            f'      <Grid Name={quoteattr("T=" + time_value)} GridType="Uniform">\n        <Time Value={t} />\n'
            f'{self.topology_geometry}{fields}{self.coordinate}      </Grid>\n')

    def write(self, path) -> None:
        """fields.xdmf at ``path`` (or fields_partN.xdmf) and its ParaView
        index, each by a temporary file and a rename."""
        head = '<?xml version="1.0" encoding="utf-8"?>\n<Xdmf Version="3.0"'
        _write(path, [head, f' xmlns:xi="{XI}">\n  <Domain>\n', self.mesh,
                      '    <Grid Name="fields" GridType="Collection" CollectionType="Temporal">\n',
                      *self.dolfinx_frames, "    </Grid>\n  </Domain>\n</Xdmf>\n"])
        notes = {"units": UNITS, **self.notes}
        info = "".join(f"      <Information Name={quoteattr(k)} Value={quoteattr(v)} />\n" for k, v in notes.items())
        _write(paraview_path(path), [head, ">\n  <Domain>\n",
                                     '    <Grid Name="fields" GridType="Collection" CollectionType="Temporal">\n',
                                     info, *self.paraview_frames, "    </Grid>\n  </Domain>\n</Xdmf>\n"])


def _text(element, level):
    """``element`` as indented XML text at nesting ``level``."""
    element = copy.deepcopy(element)
    ET.indent(element, space="  ", level=level)
    return "  " * level + ET.tostring(element, encoding="unicode").rstrip() + "\n"


def _write(path, parts):
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        f.writelines(parts)
    os.replace(path + ".tmp", path)


def paraview_path(path) -> str:
    """fields.xdmf -> paraview.xdmf, fields_partN.xdmf -> paraview_partN.xdmf."""
    folder, name = os.path.split(path)
    return os.path.join(folder, name.replace("fields", "paraview", 1))


def relocate(grid, h5_name) -> ET.Element:
    """``grid`` with its HDF data items pointing into ``h5_name`` (a path
    relative to the index) instead of the file dolfinx wrote them to."""
    grid = copy.deepcopy(grid)
    for item in grid.iter("DataItem"):
        if item.get("Format") == "HDF":
            item.text = h5_name + ":" + item.text.strip().split(":", 1)[1]
            if item.get("NumberType", "Float") == "Float":  # dolfinx writes doubles
                item.set("NumberType", "Float")
                item.set("Precision", "8")
    return grid


def _coordinate(geometry, name):
    """Attribute ``name``: the first column of the mesh's geometry, by a hyperslab."""
    data = geometry.find("DataItem")
    n, columns = (int(v) for v in data.get("Dimensions").split())
    attribute = ET.Element("Attribute", Name=name, AttributeType="Scalar", Center="Node")
    slab = ET.SubElement(attribute, "DataItem", ItemType="HyperSlab", Dimensions=f"{n} 1", Type="HyperSlab")
    ET.SubElement(slab, "DataItem", Dimensions="3 2", Format="XML").text = f"0 0 1 1 {n} 1"
    slab.append(copy.deepcopy(data))
    return attribute


# -- reading a series back ------------------------------------------------------------
def read_index(path) -> dict[str, Any]:
    """What the index ``path`` (fields.xdmf or fields_partN.xdmf) names:
    {"mesh": (h5 file, geometry dataset, topology dataset), "frames":
    [(t, {field: (h5 file, dataset)})]} with files as absolute paths. Only
    what the index names is a frame of the series."""
    folder = os.path.dirname(os.path.abspath(path))
    domain: Any = ET.parse(path).getroot().find("Domain")  # (every index SeriesIndex writes has one)

    def where(item) -> tuple[str, str]:
        file, dataset = item.text.strip().split(":", 1)
        return os.path.join(folder, file), dataset

    frames: dict[float, dict] = {}
    mesh = None
    for grid in domain.findall("Grid"):
        if grid.get("GridType") == "Uniform":
            g, t = where(grid.find("Geometry/DataItem")), where(grid.find("Topology/DataItem"))
            mesh = (g[0], g[1], t[1])
            continue
        for frame in grid.findall("Grid"):
            time_value = float(frame.find("Time").get("Value"))
            for attribute in frame.findall("Attribute"):
                frames.setdefault(time_value, {})[attribute.get("Name")] = where(attribute.find("DataItem"))
    return {"mesh": mesh, "frames": sorted(frames.items())}


def read_frame(path, names=("A", "e"), index=-1) -> dict[str, Any]:
    """{x (n, 3), cells (m, k) node indices, and each of ``names`` at the
    nodes} of a series' frame (the last by default), as its index names it."""
    found = read_index(path)
    file, geometry, topology = found["mesh"]
    with h5py.File(file, "r") as h5:
        x, cells = h5[geometry][:], h5[topology][:]
    out = {"x": np.hstack([x, np.zeros((len(x), 3 - x.shape[1]))]), "cells": cells}
    t, datasets = found["frames"][index]
    for name in names:
        file, dataset = datasets[name]
        with h5py.File(file, "r") as h5:
            out[name] = h5[dataset][:].ravel() if name != "V" else h5[dataset][:]
    out["t"] = t
    return out
