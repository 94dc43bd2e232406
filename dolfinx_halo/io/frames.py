"""PNG frames of A on 2D meshes (matplotlib, drawn at the end of a run)."""

import os

import numpy as np

from ..schedule import map_jobs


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

    def write(self, model, t, name=None) -> None:
        from ..evaluation import gather_triangles

        coords, values = gather_triangles(model.A)
        if model.comm.rank == 0:  # the whole droplet, where the model computes a part of it
            parts = model.geometry.unfold(coords)
            coords, values = np.concatenate(parts), np.concatenate([values] * len(parts))
            path = os.path.join(self.folder, name or f"A_T{t:08.3f}.png")
            if path in self.paths:  # a steady solve ends at the time it started
                path = os.path.join(self.folder, "A_steady.png")
            self._jobs.append((path, coords, values, f"{self.title}  T = {t:.3g}"))
            self.paths.append(path)

    def draw(self, comm) -> None:
        """Draw the gathered frames, each on the rank that comes free first (collective)."""
        from .plotting import plot_triangle_field

        jobs = comm.bcast(self._jobs if comm.rank == 0 else None, root=0)
        def draw_one(job) -> None:
            path, coords, values, title = job
            plot_triangle_field(coords, values, path, title, "F-actin density A", vmin=0.0, vmax=self.vmax)

        map_jobs(draw_one, jobs, comm)
        self._jobs = []
        comm.barrier()

    def _passed(self, t):
        """Move past every frame time up to t; True if any was due."""
        n = self._next
        while self._next < len(self.times) and self.times[self._next] <= t + 1e-9:
            self._next += 1
        return self._next > n

    def start(self, model, state) -> None:
        self._passed(state.t)
        if self.at_start:
            self.write(model, state.t)

    def __call__(self, model, state):
        if state.final:
            self.write(model, state.t, self.final_name)
            self.draw(model.comm)
        elif self._passed(state.t):
            self.write(model, state.t)


