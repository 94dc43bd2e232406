"""The 'newton' strategy: Newton (SNES) on the coupled steady equations, PTC
from the uniform state, parameter continuation, and linear stability."""

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.evaluation import radial_profile
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.studies.sweep import sweep
from dolfinx_halo.model.timestep import step_size


def profile(model):
    columns = radial_profile({"A": model.A, "e": model.e})
    return model.comm.bcast(columns, root=0)


@pytest.mark.parametrize("geometry, params", [
    ("cylinder", Parameters(alpha=0.1, Gamma=0.4, V0=1.0, M=0.5)),   # centre maximum, M != 0
    ("sphere", Parameters(alpha=0.5, Gamma=3.0, V0=0.5, B=0.3, nu=1.4)),  # edge maximum, superlinear
])
def test_newton_and_pseudo_time_agree(geometry, params):
    """Where both converge, the two strategies solve the same discrete
    equations: their steady profiles agree to 1e-9 (relative to max A, e; measured 1e-12 to
    4.8e-11 on 1 and 2 ranks, pseudo-time to 1e-13)."""
    model = Model(get_geometry(geometry), params, 40)
    newton = run_strategy(model, "newton", stability=False)
    assert newton.steady and newton.residual < 1e-10, newton.message
    ref = profile(model)
    model.set_initial_state()
    pt = run_strategy(model, "pseudo-time", dt=step_size(model, 8.0), tol=1e-13, T_max=2000.0)
    assert pt.steady
    got = profile(model)
    for key in ("A", "e"):
        err = np.max(np.abs(got[key] - ref[key])) / np.max(np.abs(ref[key]))
        assert err < 1e-9, (key, err)


def test_newton_converges_quadratically_from_a_neighbour():
    """Continuation: from the steady state at V0 = 1, Newton reaches V0 = 1.1
    in a few iterations with the residual falling quadratically."""
    model = Model(get_geometry("sphere"), Parameters(alpha=0.1, Gamma=2.5, V0=1.0), 60)
    assert run_strategy(model, "newton", stability=False).steady
    model.update_parameters(Parameters(alpha=0.1, Gamma=2.5, V0=1.1))
    norms = []
    solver = model.steady_system().solver
    solver.snes.setMonitor(lambda snes, its, norm: norms.append(norm))
    result = run_strategy(model, "newton", initial="current", fallback=False, stability=False)
    solver.snes.cancelMonitor()
    assert result.steady and result.iterations <= 6, (result.iterations, norms)
    rates = [np.log(norms[k + 1]) / np.log(norms[k]) for k in range(len(norms) - 1)
             if norms[k] < 1e-2 and norms[k + 1] > 1e-13]
    assert rates and max(rates) > 1.7, norms  # |F_k+1| ~ |F_k|^2 once close


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_continuation_sweep_equals_fresh_solves():
    """A sweep that continues from neighbour to neighbour gives the steady
    states that fresh solves from the uniform state give."""
    geometry = get_geometry("sphere")
    points = [Parameters(alpha=0.1, Gamma=2.5, V0=V) for V in (0.8, 1.0, 1.25, 1.5)]
    case = Case(geometry="sphere", mesh=geometry.mesh_kind, cells=40, steady=True, params=points[0], diagnose=False)
    swept = sweep(case, points, comm=MPI.COMM_SELF)
    assert all(r.steady for r in swept)
    assert any("continuation" in r.how for r in swept[1:])
    for p, r in zip(points, swept):
        model = Model(geometry, p, 40, comm=MPI.COMM_SELF)
        assert run_strategy(model, "newton", stability=False).steady
        A = profile(model)["A"]
        assert np.isclose(r.peak_A, A.max(), rtol=1e-9) and np.isclose(r.centre_A, A[0], rtol=1e-7, atol=1e-9)


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_stability_of_the_halo_and_of_a_refined_state():
    """The halo (alpha 0.1, Gamma 2.5, V0 1) is linearly stable, its slowest
    mode decaying at about the strain relaxation rate 1; at alpha = 1,
    Gamma = 0.37, V0 = 1.55 (a grey point of the old phase diagram, where the
    time loop never settled) Newton's state at 30 cells fails the strain
    balance, and the refined one is stable."""
    model = Model(get_geometry("sphere"), Parameters(alpha=0.1, Gamma=2.5, V0=1.0), 30, comm=MPI.COMM_SELF)
    stable = run_strategy(model, "newton")
    assert stable.steady and stable.stability["stable"]
    assert stable.stability["method"] == "dense"
    # the continuum's slowest rate is the strain relaxation rate, -1: 9.2e-6 off at 30 cells, 9.3e-7 at 60
    assert abs(stable.stability["max_real"] + 1) < 1e-4
    # at 30 cells this state fails the strain balance (11 %): the sweep refines it until its checks pass
    from dolfinx_halo.studies.sweep import solve_point

    coarse = run_strategy(model.__class__(model.geometry, Parameters(alpha=1.0, Gamma=0.3728, V0=1.554), 30,
                                 comm=MPI.COMM_SELF), "newton", pseudo_time_steps=0)
    assert coarse.status == "unresolved" and "balance_e" in coarse.failed_checks and coarse.stability is None
    case = Case(geometry="sphere", mesh=model.geometry.mesh_kind, cells=30, steady=True, params=model.params,
                diagnose=False)
    unstable = solve_point(case, model, Parameters(alpha=1.0, Gamma=0.3728, V0=1.554))
    assert unstable.steady and unstable.cells > 30 and unstable.residual < 1e-10
    # refined until its checks pass, the state is linearly stable: the instability found at 30 cells
    # (growth rate > 1) belonged to the under-resolved state
    assert unstable.stable is True and unstable.max_growth < 0


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_small_systems_use_petsc_lu_and_agree_with_mumps():
    """solvers.direct: PETSc's own LU on one process for small systems; the
    answer is MUMPS' to round-off."""
    from petsc4py import PETSc

    from dolfinx_halo.solvers import direct

    assert direct(MPI.COMM_SELF, 1000)["pc_factor_mat_solver_type"] == "petsc"
    assert direct(MPI.COMM_SELF, 10**6)["pc_factor_mat_solver_type"] == "mumps"
    params = Parameters(alpha=0.1, Gamma=2.5, V0=1.0)
    default = Model(get_geometry("sphere"), params, 50, comm=MPI.COMM_SELF)
    assert default.time_step.density.ksp.getPC().getFactorSolverType() == "petsc"
    opts = PETSc.Options()
    for prefix in ("halo_V_", "halo_A_", "halo_e_"):
        opts[prefix + "pc_factor_mat_solver_type"] = "mumps"
    try:
        mumps = Model(get_geometry("sphere"), params, 50, comm=MPI.COMM_SELF)
        mumps.time_step.density  # the transport solvers are built on first use, under these options
    finally:
        for prefix in ("halo_V_", "halo_A_", "halo_e_"):
            opts.delValue(prefix + "pc_factor_mat_solver_type")
    assert mumps.time_step.density.ksp.getPC().getFactorSolverType() == "mumps"
    for m in (default, mumps):
        run_strategy(m, "transient", dt=step_size(m, 4.0), T=1.0)
    assert np.allclose(default.A.x.array, mumps.A.x.array, rtol=1e-10, atol=1e-12)


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_unknown_strategy_is_a_value_error():
    model = Model(get_geometry("strip"), Parameters(), 10, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError, match="unknown strategy"):
        run_strategy(model, "runge-kutta")


def _as_dense(X):
    """A sequential PETSc AIJ matrix as a numpy array (from its CSR arrays)."""
    indptr, indices, data = X.getValuesCSR()
    n, m = X.getSize()
    D = np.zeros((n, m))
    D[np.repeat(np.arange(n), np.diff(indptr)), indices] = data
    return D


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_restricted_eigenproblem_equals_the_full_pencil():
    """The growth rates from the (A, e) support block of (-J)^-1 M (V
    eliminated exactly) are those of the whole pencil -J x = sigma M x, and
    Krylov-Schur (used above DENSE_MAX) finds the same leading one."""
    from dolfinx_halo.solvers import stability

    model = Model(get_geometry("sphere"), Parameters(alpha=1.0, Gamma=2.0, V0=1.5), 60, comm=MPI.COMM_SELF)
    assert run_strategy(model, "newton", stability=False).steady
    system = model.steady_system()
    system.load()
    J, M = system.solver.jacobian(), system.mass_matrix()
    sigma, method = stability.growth_rates(J, M)
    assert method == "dense" and sigma.size == 2 * 60  # A and e at the 61 nodes but the boundary's
    dense = [_as_dense(X) for X in (J, M)]
    mus = np.linalg.eigvals(np.linalg.solve(-dense[0], dense[1]))
    full = 1.0 / mus[np.abs(mus) > 1e-10 * np.abs(mus).max()]
    assert full.size == sigma.size
    assert max(np.min(np.abs(full - s)) / max(1.0, abs(s)) for s in sigma) < 1e-6
    krylov = stability._krylov_schur(J, M, 12, "halo_eps_", banded=True)
    lead = (1.0 / krylov)[np.argmax((1.0 / krylov).real)]
    assert abs(lead - sigma[0]) < 1e-6 * abs(sigma[0])


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_second_pass_retries_a_missed_point_from_a_state_found_elsewhere():
    """A point no rank found (here: marked so) is solved again from the nearest
    state any rank found, by continuation from it."""
    from dataclasses import replace

    from dolfinx_halo.studies.sweep import _second_pass, solve_point

    geometry = get_geometry("sphere")
    points = [Parameters(alpha=0.1, Gamma=2.5, V0=1.0), Parameters(alpha=0.1, Gamma=2.5, V0=1.2)]
    model = Model(geometry, points[0], 40, comm=MPI.COMM_SELF)
    case = Case(geometry="sphere", mesh=geometry.mesh_kind, cells=40, steady=True, params=points[0], stability=False)
    first = solve_point(case, model, points[0])
    missed = replace(first, found=False, steady=False, status="not_steady", params=points[1].as_dict())
    results = {0: first, 1: missed}
    _second_pass(case, points, results, {0: model.snapshot()}, MPI.COMM_SELF, {})
    assert results[1].found and results[1].steady and results[1].how.startswith("second pass: continuation")


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_fine_radial_meshes_converge_at_their_rounding_floor():
    """The sphere halo with P2 transport at 640 cells cannot reach |F| / |F0| = 1e-10 in
    double precision (its floor is ~2e-10): it is certified by a Newton correction at
    rounding, not reported 'not_steady' after 300 PTC steps."""
    params = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, nu=1.0)
    model = Model(get_geometry("sphere"), params, 640, 2, comm=MPI.COMM_SELF)
    result = run_strategy(model, "newton", stability=False)
    assert result.status == "steady", result.message
    assert result.iterations < 60  # PTC stops at the floor instead of wandering there
    if result.residual > 1e-10:
        assert "converged to rounding" in result.message and result.checks["residual"]["ok"]


def test_a_square_state_from_the_coarser_meshes_is_the_time_loops():
    """Grid sequencing (the 'coarse' globalisation, first on 2D meshes): the square at 64
    cells from the 32-cell state moved across, Newton-certified; the same state as the
    pseudo-time warm start from the uniform state gives (to Newton's tolerance)."""
    from dolfinx_halo.driver.strategies import Newton

    p = Parameters(alpha=0.1, Gamma=2.5, V0=1.0)
    fast = Model(get_geometry("square"), p, 64)
    found = Newton(stability=False).run(fast)
    assert found.status == "steady" and found.message.startswith("from the state on 32 cells"), found.message
    slow = Model(get_geometry("square"), p, 64, mesh=fast.mesh)  # one mesh: comparable arrays on every rank
    plain = Newton(stability=False, globalisation=("pseudo-time", "ptc")).run(slow)
    assert plain.status == "steady" and "from the state on" not in plain.message
    assert found.steps < plain.steps  # the time loop runs on the 32-cell mesh only
    for u, v in ((fast.A, slow.A), (fast.e, slow.e)):
        gap = fast.comm.allreduce(np.max(np.abs(u.x.array - v.x.array)), op=MPI.MAX)
        assert gap < 1e-6 * fast.comm.allreduce(np.max(np.abs(v.x.array)), op=MPI.MAX)


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_a_signal_in_the_eigenvalue_solve_stops_the_run(monkeypatch):
    """Ctrl-C during the linear stability is a stop, not a failed eigenvalue solve: the
    solve's failures are reported and the state stands, but a signal must end the run (it
    had been caught as "eigenvalue solve failed: SIGINT" and the run exited 0)."""
    import signal

    from dolfinx_halo.driver.strategies import newton
    from dolfinx_halo.io.signals import Stopped

    model = Model(get_geometry("sphere"), Parameters(alpha=0.1, Gamma=2.5), 40, comm=MPI.COMM_SELF)
    assert run_strategy(model, "newton", stability=False).status == "steady"

    def interrupted(*args, **kwargs):
        raise Stopped(signal.SIGINT)

    monkeypatch.setattr(newton, "growth_rates", interrupted)
    with pytest.raises(Stopped):
        newton.linear_stability(model)

    def failing(*args, **kwargs):
        raise RuntimeError("SLEPc: no convergence")

    monkeypatch.setattr(newton, "growth_rates", failing)
    assert newton.linear_stability(model) == {"computed": False,
                                              "reason": "eigenvalue solve failed: SLEPc: no convergence"}
