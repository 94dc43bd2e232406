"""The least-squares problem of a fit: residuals and their Jacobian.

For droplets k = 1..K with data (R_i, I_i, w_i) the residuals are

    r_i(theta) = sqrt(w_i) (I_i - s_k A_k(R_i; p_k)),

A_k the steady density (Newton, continued from the nearest state found so far)
at the droplet's parameters p_k, s_k its scale. theta holds the logarithms of
the fitted parameters (so every one stays positive and the Jacobian's columns
are relative sensitivities) and of the scales. The droplets share the
nondimensional parameters but V0: a droplet of radius r0_k has
V0_k = V0 r_ref / r0_k (V0 = v0 / (lambda r0); dolfinx_halo.units), V0 being
the first droplet's. The Jacobian is exact up to the solves' tolerance:
dA/dp = -(J^-1 dF/dp)_A, one solve with the Newton Jacobian per parameter
(dolfinx_halo.model.sensitivity). A is P1: its value at R is the linear
interpolant of the nodes. A measured velocity profile adds sqrt(u_i) (v_i - V(R_i)),
a FRAP recovery sqrt(u_i) (F_i - F(T_i)) (:mod:`.recovery`), each with no scale, their
Jacobians from the same sensitivities (docs/numerics.md).
"""

import math
from dataclasses import replace
from typing import Any

import numpy as np
from mpi4py import MPI

from ...case import Case
from ...geometry import RADIAL
from ...io import progress
from ...model import Model
from ...model.sensitivity import sensitivities
from ...parameters import Parameters
from ..solved import Solved
from .recovery import model_recovery
from .sampling import blur_matrix, interpolation_matrix  # noqa: F401  (interpolation_matrix: the package's)
from ...simulation import run
from ...solvers import SolverError
from ...units import V0_at_radius

#: the parameters a fit may vary, and the bounds of each (the search stays inside)
FITTABLE = {"alpha": (1e-6, 1e3), "Gamma": (1e-2, 1e2), "V0": (1e-2, 1e2), "M": (1e-6, 1e2),
            "B": (1e-6, 1e2), "nu": (1e-2, 5.0), "e_b": (1e-3, 1e2)}
#: converged states kept per droplet to continue from (the nearest first)
KEPT = 40


class Problem:
    """The residuals of ``profiles`` (Profiles) against the steady states of
    ``geometry`` (a radial one) on ``cells`` cells, varying the parameters
    ``names`` of ``base`` (Parameters)."""

    def __init__(self, profiles, geometry, names, base, cells=200, comm=MPI.COMM_SELF, velocities=None,
                 recoveries=None):
        self.profiles, self.names, self.base, self.cells = list(profiles), list(names), base, int(cells)
        #: per droplet, a measured velocity profile (Profile: R, intensity = v in the model's units) or None
        self.velocities = list(velocities) if velocities else [None] * len(self.profiles)
        #: per droplet, a measured FRAP recovery (.recovery.Recovery) or None
        self.recoveries = list(recoveries) if recoveries else [None] * len(self.profiles)
        self.case = Case(geometry=geometry, cells=self.cells, steady=True, params=base, stability=False,
                         refine="off", diagnose=False, from_start=False)
        g = self.case.geometry_object()
        radii = [p.radius_um for p in self.profiles]  # all given or none (check_request)
        self.ratio = [1.0 if r is None else V0_at_radius(1.0, r, radii[0]) for r in radii]  # V0_k / V0
        self.models = [Model(g, base, self.cells, comm=comm) for _ in self.profiles]
        if geometry not in RADIAL or self.models[0].degree != 1:  # (RADIAL: the geometry package's list)
            raise ValueError(f"a fit needs a radial geometry ({', '.join(RADIAL)}) and P1, not {geometry}")
        self.found = [Solved(KEPT) for _ in self.profiles]
        #: the radii of A's and of V's nodes (every droplet's model has the same mesh)
        self.nodes = self.models[0].Q.tabulate_dof_coordinates()[:, 0]
        self.v_nodes = self.models[0].V.function_space.tabulate_dof_coordinates()[:, 0]
        self.P = [blur_matrix(self.nodes, p.R, p.blur, p.height) for p in self.profiles]  # (blur 0: the interpolant)
        self.sqrt_w = [np.sqrt(p.weight) for p in self.profiles]
        self.Pv = [None if v is None else interpolation_matrix(self.v_nodes, v.R) for v in self.velocities]
        self.solves = 0
        self._cache = {}
        self._flow: dict[int, tuple[np.ndarray, dict[str, np.ndarray]]] = {}  # droplet -> (V, dV/dp) at the data
        self._recovered: dict[int, tuple[np.ndarray, dict[str, np.ndarray]]] = {}  # droplet -> (F, dF/dp)

    # -- parameters -------------------------------------------------------------
    @property
    def size(self) -> int:
        return len(self.names) + len(self.profiles)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [math.log(FITTABLE[n][0]) for n in self.names] + [-np.inf] * len(self.profiles)
        hi = [math.log(FITTABLE[n][1]) for n in self.names] + [np.inf] * len(self.profiles)
        return np.array(lo), np.array(hi)

    def params(self, theta, k=0) -> Parameters:
        """The Parameters of droplet k at theta."""
        values = {n: float(math.exp(t)) for n, t in zip(self.names, theta)}
        p = replace(self.base, **values)
        return replace(p, V0=p.V0 * self.ratio[k]) if self.ratio[k] != 1.0 else p

    def scales(self, theta) -> np.ndarray:
        return np.exp(np.asarray(theta)[len(self.names):])

    # -- states -------------------------------------------------------------------
    def state(self, theta) -> list[tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any]]]:
        """[(A at the data's radii, {name: dA/dname there}, summary) per droplet] at
        theta (cached for the last point); SolverError where a steady state or a
        sensitivity is not found, or a data point (or a bleached region) lies in a singular centre's core."""
        key = np.asarray(theta, float)[:len(self.names)].tobytes()  # the scales change no state
        if key not in self._cache:
            self._cache = {key: [self._droplet(k, theta) for k in range(len(self.profiles))]}
        return self._cache[key]

    def _droplet(self, k, theta):
        model, p = self.models[k], self.params(theta, k)
        starts = self.found[k].nearest(p, 3)
        self.solves += 1
        with progress.silenced():
            result = run(replace(self.case, params=p), comm=model.comm, log=lambda *a, **kw: None, model=model,
                         starts=starts)
        if not result.steady:
            raise SolverError(f"no steady state at {_words(p)}: {result.status}")
        centre = result.summary.get("centre") or {}
        if centre.get("singular") and np.any(self.profiles[k].R < centre["resolved_to"]):
            raise SolverError(f"the centre is singular at {_words(p)}: the data's innermost point has no model value")
        bleached = self.recoveries[k]
        if centre.get("singular") and bleached is not None and bleached.region[0] < centre["resolved_to"]:
            raise SolverError(f"the centre is singular at {_words(p)}: the bleached region holds its core, whose "
                              "mass the recovery does not model")
        self.found[k].add(p, model.snapshot())
        A = self.P[k] @ model.A.x.array
        dA = sensitivities(model, self.names)
        if self.Pv[k] is not None:
            self._flow[k] = (self.Pv[k] @ model.V.x.array, {n: self.Pv[k] @ dA[n]["V"] for n in self.names})
        if self.recoveries[k] is not None:
            self._recovered[k] = model_recovery((self.nodes, model.A.x.array), (self.v_nodes, model.V.x.array), dA,
                                                self.names, p, model.geometry.dim, self.recoveries[k])
        # V0 is the first droplet's: droplet k's V0 is ratio_k V0, the same relative change
        return A, {n: self.P[k] @ dA[n]["A"] for n in self.names}, result.summary

    def found_states(self) -> list[list]:
        """The states found so far, per droplet: a job's seeds (:meth:`restore_found`)."""
        return [list(f.states) for f in self.found]

    def restore_found(self, states) -> None:
        """Forget what was found since ``states`` (:meth:`found_states`), and the cached state: a
        job of the scheduler starts from its seeds, never from what its rank solved in earlier
        jobs (the answers then do not depend on how the jobs are dealt)."""
        for found, kept in zip(self.found, states):
            found.states = list(kept)
        self._cache = {}

    def reweight(self, weights) -> None:
        """The droplets' points weighted anew (a noise model's weights at the current estimate)."""
        self.profiles = [replace(p, weight=np.asarray(w, float)) for p, w in zip(self.profiles, weights)]
        self.sqrt_w = [np.sqrt(p.weight) for p in self.profiles]

    def reweight_velocities(self, factor) -> None:
        """Each velocity profile's weights times ``factor`` (the density's noise variance over the
        velocity's, both from their residuals: one sigma^2 then describes both)."""
        self.velocities = [None if v is None else replace(v, weight=v.weight * factor) for v in self.velocities]

    def flow(self, theta) -> list[tuple[np.ndarray, dict[str, np.ndarray]] | None]:
        """[(V at the velocity data's radii, {name: dV/dname there}) or None, per droplet] at theta."""
        self.state(theta)
        return [self._flow.get(k) if v is not None else None for k, v in enumerate(self.velocities)]

    def recovered(self, theta) -> list[tuple[np.ndarray, dict[str, np.ndarray]] | None]:
        """[(F at the recovery data's times, {name: dF/dname}) or None, per droplet] at theta."""
        self.state(theta)
        return [self._recovered.get(k) if c is not None else None for k, c in enumerate(self.recoveries)]

    def reweight_recoveries(self, factor) -> None:
        """Each recovery's weights times ``factor`` (as :meth:`reweight_velocities`)."""
        self.recoveries = [None if c is None else replace(c, weight=c.weight * factor) for c in self.recoveries]

    def parts(self, theta) -> dict[str, np.ndarray]:
        """The residuals by kind of data: 'density', 'velocity', 'recovery' (in that order in
        :meth:`residuals`)."""
        s = self.scales(theta)
        density = [w * (p.intensity - s[k] * A) for k, (p, w, (A, _, _))
                   in enumerate(zip(self.profiles, self.sqrt_w, self.state(theta)))]
        flow = [np.sqrt(v.weight) * (v.intensity - f[0]) for v, f in zip(self.velocities, self.flow(theta))
                if v is not None and f is not None]
        frap = [np.sqrt(c.weight) * (c.F - f[0]) for c, f in zip(self.recoveries, self.recovered(theta))
                if c is not None and f is not None]
        return {kind: np.concatenate(blocks) if blocks else np.zeros(0)
                for kind, blocks in (("density", density), ("velocity", flow), ("recovery", frap))}

    def residuals(self, theta) -> np.ndarray:
        return np.concatenate(list(self.parts(theta).values()))

    def jacobian(self, theta) -> np.ndarray:
        """d residuals / d theta (n x size): theta are logarithms, so the columns are
        -sqrt(w) s p dA/dp and -sqrt(w) s A."""
        s, n_names = self.scales(theta), len(self.names)
        blocks = []
        for k, (w, (A, dA, _)) in enumerate(zip(self.sqrt_w, self.state(theta))):
            block = np.zeros((len(A), self.size))
            p = self.params(theta, k)
            for j, name in enumerate(self.names):
                block[:, j] = -w * s[k] * getattr(p, name) * dA[name]
            block[:, n_names + k] = -w * s[k] * A
            blocks.append(block)
        # a velocity (in the model's units) and a recovery (normalised) carry no scale
        for data, modelled in ((self.velocities, self.flow(theta)), (self.recoveries, self.recovered(theta))):
            for k, (d, f) in enumerate(zip(data, modelled)):
                if d is None or f is None:
                    continue
                block = np.zeros((len(d.weight), self.size))
                p = self.params(theta, k)
                for j, name in enumerate(self.names):
                    block[:, j] = -np.sqrt(d.weight) * getattr(p, name) * f[1][name]
                blocks.append(block)
        return np.vstack(blocks)

    def best_scales(self, theta) -> np.ndarray:
        """theta with each droplet's scale the least-squares one at its state:
        s_k = sum(w I A) / sum(w A^2)."""
        theta = np.array(theta, float)
        for k, (p, (A, _, _)) in enumerate(zip(self.profiles, self.state(theta))):
            s = np.sum(p.weight * p.intensity * A) / max(np.sum(p.weight * A * A), 1e-300)
            theta[len(self.names) + k] = math.log(max(s, 1e-300))
        return theta


def _words(p):
    return ", ".join(f"{n} = {getattr(p, n):.4g}" for n in ("alpha", "Gamma", "V0", "M", "B"))
