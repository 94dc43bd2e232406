"""One run of the model from the command line or a scene: build the model, run
it with the driver's strategy (:mod:`dolfinx_halo.driver`), and write
summary.json, profile.csv and the XDMF series into a folder."""

import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np
from mpi4py import MPI

from .checkpoint import CheckpointWriter, checkpoint_identity, identity, latest_checkpoint, read_checkpoint
from .compat import DOLFINX_VERSION
from .driver import run
from .evaluation import evaluate, global_extremum
from .meshes import get_geometry
from .model import Model
from .output import FieldSeries, OutputSchedule, series_segment, write_csv, write_json
from .parameters import Parameters
from .progress import Progress
from .progress import verbosity as progress_verbosity
from .refinement import REFINE_POLICIES, policy, refine, wants_refinement
from .runfolder import FolderError
from .timestepping import step_size, time_accuracy

#: Courant numbers of the default step-size rule: time-accurate runs, and
#: pseudo-time stepping to a steady state (which does not depend on dT, see
#: dolfinx_halo.forms.transport).
CFL_TRANSIENT = 1.0
CFL_STEADY = 4.0
#: how a steady state is found: Newton by default, the certified pseudo-time loop on request
STEADY_SOLVERS = ("newton", "pseudo-time")


#: bytes per unknown of the up-front memory check (the LU fill of 2D/3D meshes included)
BYTES_PER_UNKNOWN = 4096


def available_memory():
    """MemAvailable of /proc/meminfo in bytes, or None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


@dataclass
class Case:
    """Everything that defines a run."""

    geometry: str = "sphere"
    params: Parameters = field(default_factory=Parameters)
    extent: tuple | None = None  # (Lx, Ly) of a box geometry, if not its default
    cells: int = 200
    degree: int = 1
    vdegree: int | None = None
    dt: float | None = None  # None: dT = cfl h / V0
    cfl: float | None = None  # None: CFL_STEADY when steady, else CFL_TRANSIENT
    T: float | None = None
    rtol: float | None = None  # --T runs: adaptive BDF2 of the coupled system to this local error (dolfinx_halo.bdf)
    steady: bool = False
    solver: str | None = None  # steady runs: one of STEADY_SOLVERS; None: the geometry's default
    tol: float = 1e-6  # pseudo-time: mean rates below this
    newton_tol: float = 1e-10  # newton: |F| / |F(uniform state)| below this
    T_max: float = 200.0  # pseudo-time budget, in units of 1 / min(1, Gamma)
    max_steps: int | None = None  # a steady search also gives up after this many steps
    output_interval: float | None = None  # None: 20 frames over T; a steady run: its answer only
    checkpoint_interval: float | None = None  # None: a checkpoint at the end only
    stability: bool = True  # newton: eigenvalues of the steady state
    refine: str | None = None  # 'auto' | 'off'; None: the default of dolfinx_halo.refinement

    def to_dict(self):
        return asdict(self)

    def geometry_object(self):
        g = get_geometry(self.geometry)
        if self.extent is None:
            return g
        if g.shape != "box":
            raise ValueError(f"extent applies to box geometries, not {g.name}")
        return replace(g, extent=tuple(float(v) for v in self.extent))

    @classmethod
    def from_dict(cls, data):
        data = dict(data)
        return cls(params=Parameters(**data.pop("params")), **data)

    @property
    def strategy(self):
        """The driver strategy of this case."""
        if not self.steady:
            return "bdf2" if self.rtol is not None else "transient"
        return self.solver or self.geometry_object().steady_solver

    def validate(self):
        self.geometry_object()
        self.params.validate()
        if self.cells < 2:
            raise ValueError(f"cells must be >= 2, got {self.cells}")
        if self.degree < 1 or (self.vdegree is not None and self.vdegree < 1):
            raise ValueError("degrees must be >= 1")
        if (self.T is None) == (not self.steady):
            raise ValueError("give exactly one of --T or --steady")
        if self.T is not None and not (np.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be finite and > 0, got {self.T}")
        if self.refine is not None and self.refine not in REFINE_POLICIES:
            raise ValueError(f"refine must be one of {', '.join(REFINE_POLICIES)}, not {self.refine!r}")
        if self.solver is not None and self.solver not in STEADY_SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(STEADY_SOLVERS)}, not {self.solver!r}")
        if self.rtol is not None and (self.steady or not (np.isfinite(self.rtol) and 0 < self.rtol < 1)):
            raise ValueError(f"rtol is for --T runs and must be in (0, 1), got {self.rtol}"
                             + (" with --steady" if self.steady else ""))
        for name in ("dt", "cfl", "tol", "newton_tol", "T_max", "max_steps", "output_interval",
                     "checkpoint_interval"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not self.newton_tol < 1:  # relative to the uniform state: 1 would certify the start
            raise ValueError(f"newton_tol must be < 1 (it is relative to the uniform state), got {self.newton_tol}")
        need, have = BYTES_PER_UNKNOWN * self.estimated_unknowns(), available_memory()
        if have is not None and need > have:
            raise ValueError(f"{self.cells} cells need about {need / 2**30:.3g} GiB ({self.estimated_unknowns():.3g} "
                             f"unknowns), more than the {have / 2**30:.3g} GiB available: use fewer --cells")
        return self

    def estimated_unknowns(self):
        """An upper estimate of the unknowns of this case's discretisation (V, A, e),
        for the memory check before any work."""
        g = self.geometry_object()
        k = self.vdegree or self.degree + 1
        if g.radial:
            return (k * self.cells + 1) + 2 * (self.degree * self.cells + 1)
        span = 2.0 * self.cells  # cells across a domain of diameter at most 2
        return g.dim * (k * span) ** g.dim + 2 * (self.degree * span) ** g.dim


def run_case(case, out, comm=MPI.COMM_WORLD, observers=(), log=print, initial_state=None, model=None):
    """Run ``case``, write its files into ``out`` and return the :class:`Summary`
    (summary.json's dict, with the profile columns as ``.profile`` on rank 0
    and the Model as ``.model``). ``initial_state(model)``, if given, replaces
    the uniform initial state (and a Newton solve then starts from it).
    ``model``, if given, is a Model of this case's discretisation that goes on
    from the state it holds (the end of an earlier run), at the case's
    parameters: nothing is built or compiled again."""
    case.validate()
    wall0 = time.perf_counter()
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    given = model is not None
    if not given:
        model = Model(case.geometry_object(), case.params, case.cells, case.degree, case.vdegree, comm)
    else:
        mine = (model.geometry, model.cells, model.degree, model.vdegree)
        asked = (case.geometry_object(), case.cells, case.degree, case.vdegree or case.degree + 1)
        if mine != asked:
            raise ValueError(f"the given model {mine} is not this case's discretisation {asked}")
        model.update_parameters(case.params)
    write_json(os.path.join(out, "case.json"), case.to_dict(), comm)  # validated, and the model built
    if initial_state is not None:
        initial_state(model)
        model.solve_velocity()
    cfl = case.cfl or (CFL_STEADY if case.steady else CFL_TRANSIENT)
    dt = case.dt or step_size(model, cfl)
    start = "current" if initial_state is not None or given else "uniform"
    summary = _advance(case, out, model, dt, 0.0, 0, False, observers, log, wall0, start, write=False)
    asked = case.cells
    if policy(case.refine, model.geometry, case.steady) == "auto" and wants_refinement(summary.result):
        def solve(fine, moved):  # Newton from the coarser state (then PTC); from the uniform one if not moved
            return run(fine, "newton", tol=case.newton_tol, initial="current" if moved else "uniform",
                       stability=False, **({"pseudo_time_steps": 0} if moved else {}))

        result, fine, levels = refine(model, summary.result, solve)
        if fine is not model:  # the run's files and facts from the finer state (Newton: 0 iterations)
            log(f"refine: {asked} -> {fine.cells} cells ({', '.join(levels[0]['failed_checks'])} failed)")
            case = replace(case, cells=fine.cells)
            if comm.rank == 0:  # the coarse run's checkpoints are not this case's
                shutil.rmtree(os.path.join(out, "checkpoints"), ignore_errors=True)
            summary = _advance(case, out, fine, case.dt or step_size(fine, cfl), 0.0, 0, False, observers, log,
                               wall0, "current", write=False, refined=True)
            write_json(os.path.join(out, "case.json"), case.to_dict(), comm)  # resume goes on from it
        summary.result.message = summary["message"] = result.message
        summary["refinements"] = levels
    summary["cells_asked"] = asked
    _write(out, summary, comm, log)
    return summary


def resume(out, comm=MPI.COMM_WORLD, T=None, observers=(), log=print):
    """Continue the run in ``out`` from its newest readable checkpoint (on any
    number of ranks), to its own end time or to ``T``, with the step size in
    use when the checkpoint was written; returns the new summary. Raises
    FolderError (a usage error) when case.json is incomplete or mistyped, the
    checkpoint belongs to another case, ``T`` is not beyond the checkpoint, or
    the run is finished."""
    wall0 = time.perf_counter()
    case = read_case(os.path.join(out, "case.json"))
    finished = _finished(out, comm)
    if T is not None:
        case.T, case.steady = T, False
    try:
        case.validate()
    except ValueError as err:
        raise FolderError(f"{out}/case.json: {err}") from None
    warnings = []
    path = latest_checkpoint(os.path.join(out, "checkpoints"), warnings.append) if comm.rank == 0 else None
    path = comm.bcast(path, root=0)
    for line in warnings:
        log(f"resume: {line}")
    if path is None:
        raise FolderError(f"{out} has no readable checkpoint in {out}/checkpoints: nothing to resume from")
    model = Model(case.geometry_object(), case.params, case.cells, case.degree, case.vdegree, comm)
    stored = comm.bcast(checkpoint_identity(path) if comm.rank == 0 else None, root=0)
    if stored is not None and stored != identity(model):
        differ = ", ".join(k for k in stored if stored[k] != identity(model).get(k))
        raise FolderError(f"{path} does not belong to the case in {out}/case.json ({differ} differ): "
                          f"the folder mixes two runs")
    t0, step0, dt = read_checkpoint(model, path)
    if finished and (T is None or T <= finished[1]):
        raise FolderError(f"the run in {out} is finished ({finished[0]} at T = {finished[1]:g}): nothing to "
                          f"resume; give --T beyond {max(finished[1], t0):g} to go on")
    if case.T is not None and not case.T > t0 * (1 + 1e-12):
        if T is not None or case.T < t0 * (1 - 1e-12):
            raise FolderError(f"--T {case.T:g} is not beyond the checkpoint's T = {t0:g}")
        log(f"resume: the run reached T = {t0:g} but was stopped before its summary: writing it")
    # V is the checkpoint's: the state's own (recomputing it from A and e would differ from the
    # uninterrupted run's at a checkpoint written at the end, by the lag of the coupling)
    if not dt > 0:  # a Newton checkpoint carries no step
        cfl = case.cfl or (CFL_STEADY if case.steady else CFL_TRANSIENT)
        dt = case.dt or step_size(model, cfl)
    log(f"resuming {out} from {os.path.basename(path)}: T = {t0:g}, step {step0}, dT = {dt:.4g}")
    write_json(os.path.join(out, "case.json"), case.to_dict(), comm)
    return _advance(case, out, model, dt, t0, step0, True, observers, log, wall0, "current")


#: the type(s) each case.json entry must have (None allowed where the Case default is None)
CASE_TYPES = {"geometry": str, "params": dict, "extent": (list, type(None)), "cells": int, "degree": int,
              "vdegree": (int, type(None)), "dt": (float, int, type(None)), "cfl": (float, int, type(None)),
              "T": (float, int, type(None)), "rtol": (float, int, type(None)), "steady": bool,
              "solver": (str, type(None)), "tol": (float, int),
              "newton_tol": (float, int), "T_max": (float, int), "max_steps": (int, type(None)),
              "output_interval": (float, int, type(None)), "checkpoint_interval": (float, int, type(None)),
              "stability": bool, "refine": (str, type(None))}


#: keys a case.json of an earlier version may lack (their Case default applies)
CASE_OPTIONAL = {"rtol"}


def _case_data(path, error, required=(), all_params=False):
    """The keys of a case file (TOML if ``*.toml``, else JSON), checked: known,
    typed as CASE_TYPES, ``required`` present, ``params`` known Parameters
    fields (all of them with ``all_params``); ``error(message)`` is raised."""
    try:
        if str(path).endswith(".toml"):
            import tomllib

            with open(path, "rb") as f:
                data = tomllib.load(f)
        else:
            with open(path) as f:
                data = json.load(f)
    except (OSError, ValueError) as err:
        raise error(f"cannot read {path}: {err}") from None
    if not isinstance(data, dict):
        raise error(f"{path}: not a case (a table of keys)")
    for key in required:
        if key not in data:
            raise error(f"{path}: the key '{key}' is missing")
    unknown = set(data) - set(CASE_TYPES)
    if unknown:
        raise error(f"{path}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(CASE_TYPES)})")
    for key, value in data.items():
        kind = CASE_TYPES[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
            raise error(f"{path}: '{key}' has the wrong type ({type(value).__name__}: {value!r})")
    names = [f.name for f in fields(Parameters)]
    params = data.get("params", {})
    for key in names if all_params else ():
        if key not in params:
            raise error(f"{path}: the key 'params.{key}' is missing")
    unknown = set(params) - set(names)
    if unknown:
        raise error(f"{path}: unknown key(s) params.{', params.'.join(sorted(unknown))} (known: {', '.join(names)})")
    return data


def read_case(path):
    """The Case of a run's case.json, every key required and typed (FolderError naming the key)."""
    data = _case_data(path, FolderError, [k for k in CASE_TYPES if k not in CASE_OPTIONAL], all_params=True)
    try:
        return Case.from_dict(data)
    except (TypeError, ValueError) as err:
        raise FolderError(f"{path}: {err}") from None


def case_from_file(path):
    """The Case of a file: TOML (``*.toml``) or JSON (e.g. the case.json a run
    wrote), with the keys of case.json, any but 'geometry' left out (the Case
    default applies) and ``params`` a table of Parameters fields. ValueError
    (naming the key) for an unknown key or a wrong type."""
    data = dict(_case_data(path, ValueError, ["geometry"]))
    params = dict(data.pop("params", {}))
    if data.get("extent") is not None:
        data["extent"] = tuple(data["extent"])
    return Case(params=Parameters(**params), **data)


def _finished(out, comm):
    """(status, t_end) of a run in ``out`` that finished (summary.json says
    completed or steady), else None."""
    facts = None
    if comm.rank == 0:
        try:
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            if s.get("status") in ("completed", "steady"):
                facts = (s["status"], float(s.get("t_end") or 0.0))
        except (OSError, ValueError, KeyError):
            facts = None
    return comm.bcast(facts, root=0)


def _advance(case, out, model, dt, t0, step0, append, observers, log, wall0, start, write=True, refined=False):
    strategy = case.strategy
    # a steady search writes only its answer unless frames of the search are asked for (a resumed
    # one writes it anew); a transient run 20 frames over T by default
    answer_only = case.steady and (strategy == "newton" or case.output_interval is None)
    interval = None if answer_only else (case.output_interval or case.T / 20)
    series = FieldSeries(model, series_segment(out, model.comm, first=answer_only or not append),
                         OutputSchedule(interval, t0), t0, initial=not answer_only)
    checkpoints = CheckpointWriter(os.path.join(out, "checkpoints"), case.checkpoint_interval, t0)
    options = {"transient": {"T": case.T}, "bdf2": {"T": case.T, "rtol": case.rtol},
               "pseudo-time": {"tol": case.tol, "T_max": case.T_max, "max_steps": case.max_steps},
               "newton": {"tol": case.newton_tol, "initial": start, "stability": case.stability,
                          "cfl": case.cfl,
                          "pseudo_time_steps": 20_000 if case.max_steps is None else case.max_steps}}[strategy]
    if refined and strategy == "newton":  # a refinement starts from a solved coarse state: Newton, then PTC
        options["pseudo_time_steps"] = 0
    start_state = model.snapshot() if strategy == "transient" and model.geometry.radial else None
    if strategy == "bdf2":  # its own steps: --dt, if given, is the largest
        dt = case.dt
    said = [Progress(model.comm, strategy, case.T)] if progress_verbosity() > 0 else []
    result = run(model, strategy, dt=dt, observers=[series, checkpoints, *observers, *said], t0=t0,
                 step0=step0, **options)
    if start_state is not None and result.status == "completed" and np.isclose(result.t_end, case.T):
        _judge_time_accuracy(model, result, time_accuracy(model, start_state, t0, step0, case.T, dt))
    summary = summarize(model, case, result, dt)
    summary["wall_s"] = time.perf_counter() - wall0
    summary = Summary(summary, profile_columns(model), model, result, case, wall0)
    if write:
        _write(out, summary, model.comm, log)
    return summary


def _judge_time_accuracy(model, result, check):
    """Add the time_error check to a completed radial run (its status 'unresolved' if it fails)."""
    result.checks["time_error"] = check.as_dict()
    if not check.ok:
        result.status = "unresolved"
        result.message = (result.message + "; " if result.message else "") + f"failed checks: time_error ({check.fix})"


def _write(out, summary, comm, log):
    """profile.csv and summary.json of a finished run, and a line when it is not an answer."""
    summary["wall_s"] = time.perf_counter() - summary.wall0
    write_csv(os.path.join(out, "profile.csv"), summary.profile, comm)
    write_json(os.path.join(out, "summary.json"), dict(summary), comm)
    result = summary.result
    if result.status in ("not_steady", "diverged", "unresolved") and comm.rank == 0:
        log(f"{result.status.upper().replace('_', ' ')} ({result.strategy}): {_why(summary.case, result)}")


class Summary(dict):
    """summary.json's contents, the profile columns (``.profile``, rank 0
    only: None elsewhere) that profile.csv holds, so callers need not re-read
    it, and the Model (``.model``), whose state is the run's last."""

    def __init__(self, data, profile=None, model=None, result=None, case=None, wall0=None):
        super().__init__(data)
        self.profile, self.model, self.result, self.case, self.wall0 = profile, model, result, case, wall0


def _why(case, result):
    if result.strategy == "pseudo-time" and result.status == "not_steady":
        return (f"mean rates |dA/dT| = {result.rates[0]:.3g}, |de/dT| = {result.rates[1]:.3g} are above "
                f"tol = {case.tol:g} at T = {result.t_end:g} (T_max = {case.T_max:g} / min(1, Gamma), "
                f"{result.steps} steps)" + (f"; {result.message}" if result.message else ""))
    return result.message


def profile_columns(model, samples=201):
    """r, A, e, V and the stresses along a radius, sorted by r (on rank 0): at the
    dofs of A's space for radial geometries; for meshes, at ``samples`` points on
    the ray from the centre along +x, V being the component along that ray."""
    stresses = model.stress_fields()
    V = model.velocity_in_Q()
    return model.geometry.profile({"A": model.A, "e": model.e, "V": V, **stresses}, samples)


def summarize(model, case, result, dt):
    """The summary.json contract: parameters, sizes, run facts (the driver's
    Result.facts()) and profile facts."""
    geometry = model.geometry
    diag = model.diagnostics()
    peak_A, peak_x = global_extremum(model.A, "max")
    min_A, _ = global_extremum(model.A, "min")
    max_e, _ = global_extremum(model.e, "max")
    dofs = model.num_dofs
    return {
        "params": case.params.as_dict(),
        "geometry": geometry.name,
        "dimension": geometry.dim,
        "radial": geometry.radial,
        "cells": case.cells,
        "degree": model.degree,
        "vdegree": model.vdegree,
        "dofs": sum(dofs.values()),
        "dofs_per_field": dofs,
        "ranks": model.comm.size,
        "dt": dt,
        **result.facts(),
        "steady_tol": (case.tol if case.strategy == "pseudo-time" else case.newton_tol) if case.steady else None,
        "peak_r": float(np.linalg.norm(np.asarray(peak_x) - geometry.centre_point)),
        "peak_A": peak_A,
        "center_A": float(evaluate({"A": model.A}, geometry.centre_point[None, :])["A"][0, 0]),
        "min_A": min_A,
        "max_e": max_e,
        "mass": diag["mass"],
        "volume": diag["volume"],
        "mean_A": diag["mean_A"],
        "mean_e": diag["mean_e"],
        "influx_A": diag["influx_A"],
        "dolfinx_version": DOLFINX_VERSION,
        "case": {k: v for k, v in case.to_dict().items() if k != "params"},
    }
