"""The field series a run writes for ParaView (XDMF/HDF5), and the schedule
that decides when. Observers here are called after every step as
``obs(model, state)`` (a :class:`dolfinx_halo.driver.RunState`); each owns
an :class:`OutputSchedule`, so the loop never decides what is written.

On disk a series (a run's first segment; a resumed segment is
fields_partN.xdmf with its own folder fields_partN/) is::

    fields.xdmf       the index dolfinx and meshio read: the mesh grid, then one
                      temporal collection with A, e, V at each time
    paraview.xdmf     the same frames, one dataset per time (ParaView)
    fields.h5         the mesh, written once (where dolfinx's reader looks)
    fields/frame_000000.h5, ...   one frame each: /Function/{A,e,V}/<time>

A frame's file is written under a temporary name and renamed when it is
closed; the indexes name a frame only after that, and are themselves replaced
by rename. A kill at any instant therefore leaves every index parseable and
every dataset it names complete: the frames written so far are never lost.
"""

import os
import time
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
from dolfinx import fem, io

from ..compat import function_space
from .xdmf import SeriesIndex, relocate

#: fault injection for the crash tests: "STAGE:K" stalls every rank at frame K
#: (0 the first a series writes) in STAGE - 'write' (the frame's file half
#: written: A done, e and V not), 'close' (written, not yet closed) or 'index'
#: (renamed, not yet indexed) - after touching FRAMES_FOLDER/stalled.RANK, until
#: killed; "STAGE:K:S" pauses S seconds there and goes on (a kill can then be
#: aimed at what follows, e.g. the file's close)
STALL_ENV = "DOLFINX_HALO_FAULT_STALL"


class OutputSchedule:
    """Due at every multiple of ``interval`` after ``t0`` (never, if interval is
    None), so a resumed run keeps the times of an uninterrupted one."""

    def __init__(self, interval=None, t0=0.0):
        self.interval = interval
        self._next = (np.floor(t0 / interval + 1e-9) + 1) * interval if interval else np.inf

    def due(self, t) -> bool:
        eps = 1e-9 * max(1.0, abs(t))
        if t < self._next - eps:
            return False
        while self._next <= t + eps:
            self._next += self.interval
        return True


class FieldSeries:
    """XDMF/HDF5 time series of A, e and V as P1 fields for ParaView
    (interpolated to P1 when the solution spaces are of higher degree), laid
    out as the module says: the mesh once, a file per frame, two indexes
    replaced by rename after each frame (``path`` is the index fields.xdmf or
    fields_partN.xdmf). A frame costs one HDF5 file of the frame's size and the
    two indexes' text (their frames' text is kept, not rebuilt)."""

    def __init__(self, model, path, schedule, t0=0.0, initial=True):
        """Writes the mesh, creates the frames' folder and writes the state at t0
        (unless ``initial`` is False: a steady solve writes only its answer)."""
        self.model, self.path, self.schedule = model, path, schedule
        self.comm = model.mesh.comm
        self.folder = path[:-len(".xdmf")]
        self.coordinate_field = model.geometry.coordinate_field
        mesh = model.mesh
        shape = model.geometry.velocity_shape(mesh)
        self.P1, self.P1v = function_space(mesh, 1), function_space(mesh, 1, shape)
        self.out = {
            "A": fem.Function(self.P1, name="A"),
            "e": fem.Function(self.P1, name="e"),
            "V": fem.Function(self.P1v, name="V"),
        }
        self.index = None  # rank 0: the SeriesIndex
        self.count = 0  # frames written (every rank: names the next frame's file)
        self.last_t = None
        self._stall = _stall_point()
        if self.comm.rank == 0:
            os.makedirs(self.folder, exist_ok=True)
        self.comm.barrier()
        tmp = self.folder + ".mesh.tmp.xdmf"
        with io.XDMFFile(self.comm, tmp, "w") as f:
            f.write_mesh(mesh)
        if self.comm.rank == 0:  # beside the index: dolfinx reads the mesh from fields.h5
            os.replace(tmp[:-5] + ".h5", self.folder + ".h5")
            grid = ET.parse(tmp).getroot().find("Domain").find("Grid")
            os.remove(tmp)
            self.index = SeriesIndex(relocate(grid, os.path.basename(self.folder) + ".h5"), self.coordinate_field)
        self.comm.barrier()
        if initial:
            self.write(t0)

    def write(self, t) -> None:
        """Append the model's state at time t as one frame (collective)."""
        for target in self.out.values():
            target.interpolate(getattr(self.model, target.name))
        n = self.count
        name = f"frame_{n:06d}"
        tmp = os.path.join(self.folder, name + ".tmp.xdmf")
        with io.XDMFFile(self.comm, tmp, "w") as f:
            for i, target in enumerate(self.out.values()):
                f.write_function(target, t, "/Xdmf/Domain")  # the mesh is in fields.h5
                if i == 0:
                    self._maybe_stall("write", n)
            self._maybe_stall("close", n)
        self.comm.barrier()  # every rank has closed the file
        if self.comm.rank == 0:
            os.replace(tmp[:-5] + ".h5", os.path.join(self.folder, name + ".h5"))
            collections = ET.parse(tmp).getroot().find("Domain").findall("Grid")  # type: ignore[union-attr]
            os.remove(tmp)
        self._maybe_stall("index", n)
        if self.comm.rank == 0:
            target = os.path.basename(self.folder) + f"/{name}.h5"
            grids: list[Any] = [relocate(c.find("Grid"), target) for c in collections]
            self.index.add(grids[0].find("Time").get("Value"), [g.find("Attribute") for g in grids])
            self.index.write(self.path)
        self.count += 1
        self.last_t = t

    def annotate(self, notes) -> None:
        """Add ``notes`` {name: text} to the ParaView index (Information
        elements, shown as field data) and rewrite it (collective)."""
        if self.comm.rank == 0:
            self.index.notes.update(notes)
            self.index.write(self.path)
        self.comm.barrier()

    def __call__(self, model, state):
        if state.final:
            if self.last_t is None or not np.isclose(self.last_t, state.t):
                self.write(state.t)
        elif self.schedule.due(state.t):
            self.write(state.t)

    def _maybe_stall(self, stage, n):
        if self._stall and self._stall[:2] == (stage, n):
            with open(os.path.join(self.folder, f"stalled.{self.comm.rank}"), "w") as f:
                f.write(f"{stage} {n} {os.getpid()}\n")
            pause = self._stall[2]
            while pause is None:  # until the test kills every process
                time.sleep(1.0)
            time.sleep(pause)


def _stall_point():
    spec = os.environ.get(STALL_ENV)
    if not spec:
        return None
    stage, k, *pause = spec.split(":")
    return stage, int(k), float(pause[0]) if pause else None


def series_segment(folder, comm, first=False) -> str:
    """Path of a run's next field series: fields.xdmf for its first segment
    (``first``), else the first free fields_partN.xdmf (N = 2, 3, ...): each
    resumed segment gets files of its own (ParaView opens them together), and
    the frames a killed segment left half-written (``*.tmp.*``) are removed."""
    path = None
    if comm.rank == 0:
        path = os.path.join(folder, "fields.xdmf")
        n = 2
        while not first and os.path.exists(path):
            _remove_partial(path[:-5])
            path = os.path.join(folder, f"fields_part{n}.xdmf")
            n += 1
    return comm.bcast(path, root=0)


def _remove_partial(frames_folder):
    if os.path.isdir(frames_folder):
        for name in os.listdir(frames_folder):
            if ".tmp." in name or name.startswith("stalled."):
                os.remove(os.path.join(frames_folder, name))
