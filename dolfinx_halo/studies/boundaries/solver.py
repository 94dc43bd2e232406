"""The boundaries' steady states: one radial geometry on one rank's Models (N and 2N cells), each
solve continued from the nearest state found so far in the same job (a job starts from its own seed,
never from what its rank solved before: the answers do not depend on how jobs are dealt), and its
facts at (ln Gamma, ln V0)."""

import math
from dataclasses import replace
from typing import Any, Callable

from mpi4py import MPI

from ...centre import centre_report, resolved_peak
from ...case import Case
from ...driver.result import stability_facts
from ...evaluation import radial_profile
from ...io import progress
from ...io.files import as_float
from ...model import Model
from ...parameters import Parameters
from ...simulation import run
from ..solved import Solved
from .classes import settled_value, state_class, test_functions


class Solver:
    """Steady states of one radial geometry on one rank's Models, each continued from the
    nearest state found so far; ``facts(x)`` at x = (ln Gamma, ln V0). The test functions
    are Richardson-extrapolated from ``cells`` and 2 ``cells`` (both second order:
    g = g_2N + (g_2N - g_N) / 3); the other facts are the finer state's."""

    def __init__(self, geometry, cells, base):
        self.geometry, self.base, self.cells = geometry, base, cells
        self.models = [Model(geometry, base, n, comm=MPI.COMM_SELF) for n in (cells, 2 * cells)]
        self.found = [Solved(), Solved()]  # per Model
        self.solves = 0

    def seed(self, states=()) -> None:
        """Forget the states found so far; ``states`` [(x, radial columns)] (:meth:`state_columns`
        of any Solver of this geometry), moved to both Models, are the job's first starts."""
        self.found = [Solved(), Solved()]
        for x, columns in states:
            for model, found in zip(self.models, self.found):
                self.geometry.set_profile(model, columns)
                found.add(self.params(x), model.snapshot())

    def state_columns(self) -> dict[str, Any]:
        """The finer Model's state (after a :meth:`facts` that found one) as radial columns: a seed."""
        columns = radial_profile(self.models[1].state())  # the Models are this rank's own (its root)
        assert columns is not None
        return columns

    def params(self, x) -> Parameters:
        return replace(self.base, Gamma=float(math.exp(x[0])), V0=float(math.exp(x[1])))

    def _solve(self, k, p, stability):
        model = self.models[k]
        self.solves += 1
        starts = self.found[k].nearest(p, 3)
        case = Case(geometry=self.geometry.name, mesh=self.geometry.mesh_kind, cells=model.cells, steady=True,
                    params=p, stability=stability, refine="off", diagnose=False,
                    from_start=False)
        with progress.silenced():
            result = run(case, comm=MPI.COMM_SELF, log=lambda *a, **k: None, model=model, starts=starts)
        if not result.steady:
            return None, result
        self.found[k].add(p, model.snapshot())
        return result.profile, result

    def facts(self, x, stability=False) -> dict[str, Any] | None:
        p = self.params(x)
        coarse, rough = self._solve(0, p, stability)
        result: Any  # not None where profile is not
        profile, result = self._solve(1, p, stability) if coarse is not None else (None, None)
        if profile is None:
            return None
        d = self.geometry.dim
        g_c, g_e = (fine + (fine - rough) / 3.0 for fine, rough in
                    zip(test_functions(profile, p, d), test_functions(coarse, p, d)))
        centre = centre_report(profile, p, d)
        peak_A, peak_r = resolved_peak(profile, centre)
        _, growth, oscillatory = stability_facts(result.stability)
        _, growth_coarse, _ = stability_facts(rough.stability)
        return {"Gamma": p.Gamma, "V0": p.V0, "centre": g_c, "edge": g_e, "class": state_class(g_c, g_e),
                "peak_A": peak_A, "peak_r": peak_r, "kappa": centre["kappa"],
                "growth": as_float(growth), "growth_coarse": as_float(growth_coarse),
                "oscillatory": bool(oscillatory), "cells": self.cells}

    def g(self, test) -> Callable[[Any], float | None]:
        def value(x) -> float | None:
            f = self.facts(x, stability=test == "growth")
            return None if f is None else settled_value(f, test)
        return value
