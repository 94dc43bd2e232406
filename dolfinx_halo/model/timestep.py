"""One lagged backward-Euler step of the model (the 'transient' and 'pseudo-time'
strategies step with it):

1. the force balance for V from the current A and e (its matrix is fixed in time),
2. backward-Euler SUPG steps of A and e with that V (:func:`dolfinx_halo.forms.advection_reaction`),
   the stabilising part of the stress-compression feedback taken implicitly.
"""

import numpy as np
import ufl
from mpi4py import MPI

import dolfinx_halo.forms as forms
from ..solvers import TRANSPORT, LinearSolver, SolverError, direct


class TimeStep:
    """The density and strain solvers of one step of ``model`` (prefixes ``halo_A_``, ``halo_e_``)."""

    def __init__(self, model):
        self.model = model
        ops, c = model.ops, model.c
        u, q = ufl.TrialFunction(model.Q), ufl.TestFunction(model.Q)
        # the stress-compression feedback on A at the old state, on e with the new A
        dA, _ = forms.compression_response(model.A_old, model.e_old, c)
        _, de = forms.compression_response(model.A, model.e_old, c)
        a_A, L_A = forms.advection_reaction(ops, u, q, model.A_old, model.V, model.dt, c.B, c.Gamma, feedback=-dA)
        # banded (radial) systems are small: direct; on meshes, GMRES + ILU
        options = direct(model.comm, model.num_dofs["A"], True) if model.geometry.banded else TRANSPORT
        self.density = LinearSolver(a_A, L_A, model.bcs_A, model.A, "halo_A_", options)
        s, k = forms.strain_relaxation(model.e_old, c.q)
        a_e, L_e = forms.advection_reaction(ops, u, q, model.e_old, model.V, model.dt, s, k, feedback=-de)
        self.strain = LinearSolver(a_e, L_e, model.bcs_e, model.e, "halo_e_", options)

    def advance(self, dt) -> tuple[float, float]:
        """One step of length dt; returns the L1 rates (|dA/dT|, |de/dT|) relative
        to the volume, i.e. the mean absolute rate of change."""
        model = self.model
        model.dt.value = dt
        model.velocity.solve()
        self.density.solve()
        self.strain.solve()
        for u in (model.V, model.A, model.e):  # collectively: every rank raises, or none
            if not model.comm.allreduce(bool(np.all(np.isfinite(u.x.array))), op=MPI.LAND):
                raise SolverError(f"non-finite values in {u.name} after a step of dt = {dt:g}")
        f = model.functionals
        rates = f.integrate("rate_A") / f.volume, f.integrate("rate_e") / f.volume
        model.commit()
        return rates


def step_size(model, cfl=1.0) -> float:
    """dT = cfl * h_min / max(V0, max|V|): a Courant number ``cfl`` for the
    fastest flow (the boundary speed V0 unless myosin speeds the flow up)."""
    speed = max(float(model.c.V0.value), model.max_speed())
    return cfl * model.h_min() / speed


def check_step(model) -> float:
    """The short step of the pseudo-time certificate: Courant number 1, at most
    0.1 / max(1, Gamma) (dolfinx_halo.driver.strategies.pseudo_time)."""
    return min(step_size(model, 1.0), 0.1 / max(1.0, float(model.c.Gamma.value)))
