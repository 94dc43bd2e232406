"""What is computed from a model's state: named integrals (mass, rates, influx,
the integrated relaxation law), the diagnostics of summary.json, lumped volume
weights and the radial-balance stresses."""

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

import dolfinx_halo.forms as forms
from ..compat import interpolation_points
from ..solvers import LinearSolver


class Functionals:
    """The named functionals of ``model`` (UFL), each compiled on its first
    :meth:`integrate` (a Newton run never asks for the rates)."""

    def __init__(self, model):
        self.model = model
        ops, c = model.ops, model.c
        self._ufl = {
            "volume": forms.integral(ops, fem.Constant(model.mesh, PETSc.ScalarType(1.0))),
            "mass": forms.integral(ops, model.A),
            "strain_integral": forms.integral(ops, model.e),
            "rate_A": forms.rate_l1(ops, model.A, model.A_old, model.dt),
            "rate_e": forms.rate_l1(ops, model.e, model.e_old, model.dt),
            "influx_A": forms.boundary_influx(ops, model.V, model.A_boundary),
            "influx_e": forms.boundary_influx(ops, model.V, c.e_b),
            "outflux_A": forms.boundary_outflux(ops, model.V, model.A),
            "outflux_e": forms.boundary_outflux(ops, model.V, model.e),
            # the relaxation law k(e)(1 - e) integrated (the strain balance of the checks)
            "relaxation": forms.integral(ops, forms.strain_relaxation(model.e, c.q)[0] * (1.0 - model.e)),
        }
        self._compiled = {}
        self._weights = self._stresses = None
        self.volume = self.integrate("volume")  # the mesh does not move

    def integrate(self, name) -> float:
        """Value of a named functional, summed over ranks (collective)."""
        if name not in self._compiled:
            self._compiled[name] = fem.form(self._ufl[name])
        return self.model.comm.allreduce(fem.assemble_scalar(self._compiled[name]), op=MPI.SUM)

    def diagnostics(self) -> dict[str, Any]:
        """Volume, mass, means and boundary fluxes, of the whole droplet. A mesh that
        leaves out a singular centre (r < r_min) leaves out what the centre holds;
        integrating the steady equations over that core gives it exactly from the flux
        F into it: int A = (F_A + B |core|) / Gamma, and for the linear law int e =
        F_e + |core| (the quadratic law's is left to the centre's power law: None).
        'core_content' holds these, 'mass', 'mean_A', 'mean_e' include them,
        'mesh_mass' and 'volume' (the mesh's, what the balances integrate) not."""
        model = self.model
        mesh_mass, mesh_e = self.integrate("mass"), self.integrate("strain_integral")
        inner = model.geometry.inner_end
        out_A, out_e = (self.integrate("outflux_A"), self.integrate("outflux_e")) if inner else (0.0, 0.0)
        droplet = self.volume / (1.0 - (inner / model.geometry.radius()) ** model.geometry.dim) if inner else self.volume
        core = droplet - self.volume
        gamma = max(float(model.c.Gamma.value), 1e-300)
        content = {"volume": core, "A": (out_A + float(model.c.B.value) * core) / gamma,
                   "e": out_e + core if float(model.c.q.value) == 0.0 or not inner else None}
        mass = mesh_mass + content["A"]
        return {"volume": self.volume, "droplet_volume": droplet, "mass": mass, "mesh_mass": mesh_mass,
                "mean_A": mass / droplet, "mesh_strain": mesh_e, "core_content": content,
                "mean_e": (mesh_e + content["e"]) / droplet if content["e"] is not None else None,
                "influx_A": self.integrate("influx_A"), "influx_e": self.integrate("influx_e"),
                "outflux_A": out_A, "outflux_e": out_e}

    def node_weights(self) -> np.ndarray:
        """int phi_i over the domain for the owned dofs of A's space (the lumped mass)."""
        if self._weights is None:
            self._weights = lumped_weights(self.model.ops, self.model.Q)
        return self._weights

    def stress_fields(self) -> dict[str, Any]:
        """The radial-balance stresses as Functions in the space of A:
        viscous (2 eta + eta') div V (L2 projection, with the volume element),
        elastic alpha A_+^nu (1 - e) and myosin M A (nodal interpolation), total."""
        model = self.model
        if self._stresses is None:
            ops, c = model.ops, model.c
            fields = {k: fem.Function(model.Q, name=k) for k in
                      ("sigma_viscous", "sigma_elastic", "sigma_myosin", "sigma_total")}
            u, q = ufl.TrialFunction(model.Q), ufl.TestFunction(model.Q)
            viscous = forms.effective_viscous_stress(ops, model.V, c.eta, c.eta_prime)
            projector = LinearSolver(u * q * ops.J * ops.dx, viscous * q * ops.J * ops.dx, [],
                                     fields["sigma_viscous"], "halo_proj_", model.fixed_matrix_solver(),
                                     constant_matrix=True)
            points = interpolation_points(model.Q)
            expressions = {
                "sigma_elastic": fem.Expression(forms.elastic_stress(model.A, model.e, c.alpha, c.nu), points),
                "sigma_myosin": fem.Expression(forms.myosin_stress(model.A, c.M), points),
            }
            self._stresses = fields, projector, expressions
        fields, projector, expressions = self._stresses
        projector.solve()
        for name, expr in expressions.items():
            fields[name].interpolate(expr)
        fields["sigma_total"].x.array[:] = sum(fields[k].x.array for k in
                                               ("sigma_viscous", "sigma_elastic", "sigma_myosin"))
        return dict(fields)


def lumped_weights(ops, space) -> np.ndarray:
    """int phi_i over the domain (the volume element included) for the owned
    dofs of a scalar ``space``: the lumped mass, the weights of volume L1 norms."""
    import dolfinx.fem.petsc as fem_petsc

    b = fem_petsc.assemble_vector(fem.form(forms.integral(ops, ufl.TestFunction(space))))
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    weights = b.getArray().copy()
    b.destroy()
    return weights
