"""Registry of the scenes in demos/ and the default way to run one."""

import dataclasses
import importlib
import inspect
import os
import pkgutil
from types import ModuleType
from typing import Any

from mpi4py import MPI

from dolfinx_halo import demos
from .case import Case
from .io.frames import FrameWriter
from .io.runfolder import RunFolder, scene_folder
from .simulation import run


def names() -> list[str]:
    """Names of every demos/demo_*.py, sorted (nothing is imported)."""
    return sorted(m.name for m in pkgutil.iter_modules(demos.__path__) if m.name.startswith("demo_"))


def load(name) -> ModuleType:
    """The scene module ``name``."""
    return importlib.import_module(f"{demos.__name__}.{name}")


def available() -> dict[str, ModuleType]:
    """{name: module} of every scene, sorted by name (imports them all)."""
    return {name: load(name) for name in names()}


def describe(module) -> str:
    """First line of a scene's docstring, without its name."""
    line = (module.__doc__ or "").strip().splitlines()[0]
    return line.split(":", 1)[-1].strip()


def scene_case(module, quick=False, params=None, **overrides) -> Case | None:
    """The scene's Case, with the QUICK overrides, then ``overrides`` (Case
    fields) and ``params`` (Parameters fields, --set) applied; None for a
    scene of scenes (no SCENE of its own)."""
    if getattr(module, "SCENE", None) is None:
        return None
    changes = dict(getattr(module, "QUICK", {})) if quick else {}
    given = {k: v for k, v in overrides.items() if v is not None}
    if hasattr(module, "overrides"):  # the scene's own reading of them (demo_merge: a round droplet's reduction)
        given = module.overrides(given, quick)
    changes.update(given)
    case = dataclasses.replace(module.SCENE, **changes)
    if params:
        case = dataclasses.replace(case, params=dataclasses.replace(case.params, **params))
    return case


def scene_in_words(name, summary, folder) -> str:
    """The closing sentence of scene ``name``: the scene's own ``summary_in_words(summary)``
    if it has one, else that of a single run, else where its results are."""
    module = load(name)
    if hasattr(module, "summary_in_words"):
        return f"{name}: {module.summary_in_words(summary)} - {folder}"
    if summary and "peak_A" in summary and "status" in summary:
        from .report import run_in_words

        return f"{name}: {run_in_words(summary, folder)}"
    return f"{name}: finished - its figures, tables and summary.json are in {folder}"


def run_scene(name, out=None, quick=False, comm=MPI.COMM_WORLD, log=print, params=None, **overrides) -> dict[str, Any]:
    """Run scene ``name`` into ``out`` (default: its own folder, results/NAME); returns its summary."""
    module = load(name)
    case: Any  # a Case where the scene has no run() of its own (it has a SCENE)
    case = scene_case(module, quick, params=params, **overrides)
    out = out or scene_folder(name)
    if hasattr(module, "run"):
        extra = {"quick": quick} if "quick" in inspect.signature(module.run).parameters else {}
        return module.run(case, out, comm=comm, log=log, **extra)
    folder = RunFolder(out, comm)
    geometry = case.geometry_object()
    observers = []
    if geometry.draws_frames:
        observers.append(FrameWriter(out, title=f"{name}: A"))
    result = run(case, folder, comm=comm, log=log, observers=observers)
    summary: Any = result.summary
    if comm.rank == 0 and geometry.draws_profile:
        from .io.plotting import plot_radial_profile

        profile = result.profile
        p = case.params
        title = (f"{name}: {case.geometry}, alpha={p.alpha:g}, Gamma={p.Gamma:g}, V0={p.V0:g}, "
                 f"M={p.M:g}, B={p.B:g}, nu={p.nu:g}; T={summary['t_end']:.3g}")
        plot_radial_profile(profile, folder.join("profile.png"), title)
    comm.barrier()
    return summary
