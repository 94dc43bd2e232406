"""A Case: everything that defines a run, validated before any work, and how
it is read from a file (TOML, or the case.json a run wrote)."""

import json
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from .driver.policy import policy_for
from .driver.refinement import REFINE_POLICIES
from .driver.strategies import STEADY_SOLVERS, STRATEGIES, Continuation, Options, Strategy
from .geometry import Geometry, get_geometry
from .io.runfolder import FolderError
from .model import Model
from .parameters import Parameters

#: bytes per unknown of the up-front memory check (the LU fill of 2D/3D meshes included)
BYTES_PER_UNKNOWN = 4096


def available_memory() -> int | None:
    """MemAvailable of /proc/meminfo in bytes, or None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


@dataclass(frozen=True)
class Case:
    """Everything that defines a run; frozen (vary it with dataclasses.replace)."""

    geometry: str = "sphere"
    params: Parameters = field(default_factory=Parameters)
    extent: tuple | None = None  # (Lx, Ly) of a box geometry, (R,) of a round or radial droplet, if not its default
    mesh: str | None = None  # 'uniform' | 'graded' (radial); None: the geometry's default for the case
    cells: int = 200  # cells per unit length, 1 / h (Geometry.create_mesh)
    degree: int = 1
    vdegree: int | None = None
    dt: float | None = None  # None: dT = cfl h / V0
    cfl: float | None = None  # None: the strategy's default Courant number
    T: float | None = None
    rtol: float | None = None  # --T runs: adaptive BDF2 to this local error
    steady: bool = False
    solver: str | None = None  # steady runs: one of STEADY_SOLVERS; None: the geometry's default
    tol: float = 1e-6  # pseudo-time: mean rates below this
    newton_tol: float = 1e-10  # newton: |F| / |F(uniform state)| below this
    T_max: float = 200.0  # pseudo-time budget, in units of 1 / min(1, Gamma)
    max_steps: int | None = None  # a steady search also gives up after this many steps
    output_interval: float | None = None  # None: 20 frames over T; a steady run: its answer only
    checkpoint_interval: float | None = None  # None: a checkpoint at the end only
    stability: bool = True  # newton: eigenvalues of the steady state
    refine: str | None = None  # "auto" | "off"; None: the geometry's default
    diagnose: bool = True  # a run without an answer is probed for why (dolfinx_halo.driver.probe)
    from_start: bool = True  # a radial steady answer is held against what the uniform start does (driver/start.py)

    def __post_init__(self):
        self.validate()  # validated once, at construction (replace() constructs anew)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def geometry_object(self) -> Geometry:
        g = get_geometry(self.geometry)
        g = g if self.extent is None else g.with_extent(self.extent)
        g = g.meshed(self.mesh or policy_for(g).default_mesh(g, STRATEGIES[self.strategy].resolves_centre))
        return g.resolving_layer(self.params)

    def model(self, comm, mesh=None, params: Parameters | None = None) -> "Model":
        """The Model of this case (its geometry, cells, degrees) on ``comm`` (on ``mesh`` if given;
        at ``params`` instead of the case's): the one place a Case becomes a Model."""
        return Model(self.geometry_object(), params or self.params, self.cells, self.degree, self.vdegree, comm,
                     mesh=mesh)

    @classmethod
    def from_dict(cls, data) -> "Case":
        data = dict(data)
        return cls(params=Parameters(**data.pop("params")), **data)

    @property
    def strategy(self) -> str:
        """The name of this case's strategy (dolfinx_halo.driver.strategies)."""
        if not self.steady:
            return "bdf2" if self.rtol is not None else "transient"
        return self.solver or policy_for(get_geometry(self.geometry)).steady_solver

    def options(self) -> Options:
        """The strategies' Options of this case (the one object they read)."""
        return Options(params=self.params, T=self.T, dt=self.dt, cfl=self.cfl, rtol=self.rtol, tol=self.tol,
                       newton_tol=self.newton_tol, T_max=self.T_max, max_steps=self.max_steps,
                       stability=self.stability)

    def strategy_for(self, model, start="uniform", dt=None, starts=None) -> Strategy:
        """The Strategy of this case on ``model`` (see Strategy.from_options); with
        ``starts`` (a sweep's converged neighbours, maybe none yet) a Newton search
        is the 'continuation' from them."""
        if starts is not None and self.strategy == "newton":
            return Continuation.from_options(self.options(), model, start, dt, starts=starts)
        return STRATEGIES[self.strategy].from_options(self.options(), model, start, dt)

    def validate(self) -> "Case":
        """Raise ValueError for a case that cannot run (called at construction)."""
        self.geometry_object()
        if self.cells < 2:
            raise ValueError(f"cells must be >= 2, got {self.cells}")
        if self.degree < 1 or (self.vdegree is not None and self.vdegree < 1):
            raise ValueError("degrees must be >= 1")
        if (self.T is None) == (not self.steady):
            raise ValueError("give exactly one of --T or --steady")
        if self.T is not None and not (np.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be finite and > 0, got {self.T}")
        if self.mesh == "focused" and not self.steady and self.rtol is None and self.dt is None:
            raise ValueError("--mesh focused has cells of 1e-6 at R = 0: a Courant step there is ~1e-6 "
                             "(a run to T = 1 took 539124 steps); give --rtol (adaptive BDF2) or --dt")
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

    def estimated_unknowns(self) -> float:
        """An upper estimate of the unknowns of this case's discretisation (V, A, e),
        for the memory check before any work."""
        return self.geometry_object().estimated_unknowns(self.cells, self.degree, self.velocity_degree())

    def velocity_degree(self) -> int:
        """The Lagrange degree of V: the case's, else its geometry's default."""
        return self.vdegree or self.geometry_object().velocity_degree(self.degree)


#: the type(s) each case.json entry must have (None allowed where the Case default is None)
CASE_TYPES = {"geometry": str, "params": dict, "extent": (list, type(None)), "mesh": (str, type(None)),
              "cells": int, "degree": int,
              "vdegree": (int, type(None)), "dt": (float, int, type(None)), "cfl": (float, int, type(None)),
              "T": (float, int, type(None)), "rtol": (float, int, type(None)), "steady": bool,
              "solver": (str, type(None)), "tol": (float, int),
              "newton_tol": (float, int), "T_max": (float, int), "max_steps": (int, type(None)),
              "output_interval": (float, int, type(None)), "checkpoint_interval": (float, int, type(None)),
              "stability": bool, "refine": (str, type(None)), "diagnose": bool,
              "from_start": bool}


#: keys a case.json of an earlier version may lack (their Case default applies)
CASE_OPTIONAL = {"rtol", "mesh", "diagnose", "from_start"}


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


def read_case(path) -> Case:
    """The Case of a run's case.json, every key required and typed (FolderError naming the key)."""
    data = _case_data(path, FolderError, [k for k in CASE_TYPES if k not in CASE_OPTIONAL], all_params=True)
    try:
        return Case.from_dict(data)
    except (TypeError, ValueError) as err:
        raise FolderError(f"{path}: {err}") from None


def case_data_from_file(path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The keys of a case file: TOML (``*.toml``) or JSON (e.g. the case.json a run
    wrote), those of case.json, any but 'geometry' left out (the Case default
    applies) and ``params`` a table of Parameters fields: (Case fields, params),
    to be made a Case with the options given on top. ValueError (naming the key)
    for an unknown key or a wrong type."""
    data = dict(_case_data(path, ValueError, ["geometry"]))
    params = dict(data.pop("params", {}))
    if data.get("extent") is not None:
        data["extent"] = tuple(data["extent"])
    return data, params


