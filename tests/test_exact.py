"""Verification against the closed forms of dolfinx_halo.exact: the alpha = 0
steady state (V = -V0 R, A and e powers of R) and the exact steady means.

Errors are measured in the volume-weighted L2 norm: the centre value of e
converges in pseudo-time only like exp(-(1 - d V0) T) and carries no volume,
so a max norm would test the stopping time rather than the discretisation.
"""

import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

from dolfinx_halo import exact
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.model.timestep import step_size

RADIAL = {"strip": 1, "cylinder": 2, "sphere": 3}


def steady_model(geometry, params, cells):
    """The steady state by Newton (relative residual 1e-10)."""
    model = Model(get_geometry(geometry), params, cells)
    result = run_strategy(model, "newton", stability=False)
    assert result.steady, f"no steady state: {result.message}"
    return model


def l2_error(model, u, exact):
    ops = model.ops
    err = fem.form((u - exact) ** 2 * ops.J * ops.dx)
    return np.sqrt(model.comm.allreduce(fem.assemble_scalar(err), op=MPI.SUM))


def exact_alpha0(model, p):
    """(A, e, V) of dolfinx_halo.exact as UFL expressions on the model's mesh."""
    d, r = model.geometry.dim, model.ops.r
    return (exact.density_alpha0(r, p.Gamma, p.V0, p.B, d), exact.strain_alpha0(r, p.V0, p.e_b, d),
            -p.V0 * r)


@pytest.mark.parametrize("geometry", list(RADIAL))
@pytest.mark.parametrize("B", [0.0, 0.5])
def test_alpha0_steady_state_converges_at_second_order(geometry, B):
    p = Parameters(alpha=0.0, M=0.0, Gamma=1.5, V0=0.2, B=B)
    cells = [20, 40, 80]
    errors = {"A": [], "e": [], "V": []}
    for n in cells:
        model = steady_model(geometry, p, n)
        A, e, V = exact_alpha0(model, p)
        errors["A"].append(l2_error(model, model.A, A))
        errors["e"].append(l2_error(model, model.e, e))
        errors["V"].append(l2_error(model, model.V, V))
    # measured on 1 and 2 ranks: orders 1.967-1.994; at 80 cells A 1.0e-4-2.5e-4, e 2.1e-5-6.3e-5
    for name, bound in (("A", 1e-3), ("e", 3e-4)):
        orders = np.log2(np.array(errors[name][:-1]) / np.array(errors[name][1:]))
        assert np.all(orders > 1.9), f"{geometry} B={B} {name}: errors {errors[name]}, orders {orders}"
        assert errors[name][-1] < bound, (name, errors[name])
    assert max(errors["V"]) < 1e-12  # V = -V0 R lies in the P2 velocity space (measured 1.2e-15: round-off)


@pytest.mark.parametrize("geometry", list(RADIAL))
def test_steady_means_are_exact_for_elastic_and_active_networks(geometry):
    d = RADIAL[geometry]
    p = Parameters(alpha=0.1, M=1.0, B=0.5, Gamma=2.5, V0=1.0, e_b=1.0)
    errors = []
    for n in (50, 100):
        model = steady_model(geometry, p, n)
        diag = model.functionals.diagnostics()
        errors.append((abs(diag["mean_A"] - exact.mean_density(p.Gamma, p.V0, p.B, d)),
                       abs(diag["mean_e"] - exact.mean_strain(p.V0, p.e_b, d))))
    (eA1, ee1), (eA2, ee2) = errors
    # measured on 1 and 2 ranks at 100 cells: A 6.6e-7-2.6e-5, e 1.7e-5-2.6e-4 (the sphere the largest),
    # falling 3.9-4.0x from 50 cells: second order
    assert eA2 < 1e-4 and ee2 < 1e-3, errors
    assert eA1 / eA2 > 3.5 and ee1 / ee2 > 3.5, f"mean errors do not fall at second order: {errors}"


def test_quadratic_law_keeps_mean_A_exact():
    """The A balance does not depend on the strain law: mean A = 3 V0 / Gamma."""
    p = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, relaxation="quadratic")
    model = steady_model("sphere", p, 100)
    assert abs(model.functionals.diagnostics()["mean_A"] - 1.2) < 5e-5  # measured 9.3e-6 on 1 and 2 ranks


def test_changing_parameters_needs_no_new_model():
    """update_parameters (continuation: Newton from the state at other
    parameters) gives the steady state of a fresh model."""
    p1 = Parameters(alpha=0.0, Gamma=1.5, V0=0.2, B=0.5, eta=1.0, eta_prime=-1.0)
    p2 = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, B=0.0, eta=0.8, eta_prime=-0.3)
    model = steady_model("sphere", p1, 40)
    model.update_parameters(p2)
    assert run_strategy(model, "newton", initial="current", stability=False).steady  # too far: PTC takes over
    fresh = steady_model("sphere", p2, 40)
    assert np.allclose(model.A.x.array, fresh.A.x.array, atol=1e-9)
    assert np.allclose(model.V.x.array, fresh.V.x.array, atol=1e-9)
    # the time loop's fixed velocity matrix follows eta, eta' too
    model.update_parameters(p1)
    model.set_initial_state()
    model.update_parameters(p2)
    model.set_initial_state()
    assert run_strategy(model, "pseudo-time", dt=step_size(model, 8.0), tol=1e-11, T_max=500.0).steady
    assert np.allclose(model.A.x.array, fresh.A.x.array, atol=1e-9)  # to tol 1e-11: 3.4e-11 on 1 and 2 ranks
