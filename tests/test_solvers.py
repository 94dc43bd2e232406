"""Solver configuration: one solver's default options never leak into the next."""

import pytest
from mpi4py import MPI

from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_defaults_do_not_leak_between_models():
    """A square model (iterative transport defaults) and then a radial one
    (direct solves) under the same prefixes: each keeps its own defaults."""
    square = Model(get_geometry("square"), Parameters(), 8, comm=MPI.COMM_SELF)
    sphere = Model(get_geometry("sphere"), Parameters(), 20, comm=MPI.COMM_SELF)
    assert square.time_step.strain.ksp.getType() == "gmres"
    assert sphere.time_step.strain.ksp.getType() == "preonly"
    assert sphere.time_step.density.ksp.getPC().getType() == "lu"


def _square_steady(cells, monkeypatch=None, iterative=False):
    import dolfinx_halo.solvers.fieldsplit as fieldsplit
    from dolfinx_halo import Case, run

    if iterative:
        monkeypatch.setattr(fieldsplit, "COUPLED_ITERATIVE", {2: 0, 3: 0})  # the mesh's size would decide
    case = Case(geometry="square", cells=cells, steady=True, params=Parameters(alpha=0.1, Gamma=2.5, V0=1.0),
                stability=False)
    result = run(case, log=lambda *a, **k: None)
    assert result.status == "steady", result.message
    return result


def test_the_coupled_solve_by_fieldsplit_gives_lus_state_with_iterations_flat_in_h(monkeypatch):
    """GMRES + fieldsplit (BoomerAMG on each of V, A, e) against LU on the square: the same
    steady state; KSP iterations per solve grow by less than 1.5x from 16 to 32 cells."""
    import numpy as np

    lu = _square_steady(16)
    fs = _square_steady(16, monkeypatch, iterative=True)
    assert lu.summary["linear_iterations"] == 1.0  # a direct solve
    for key in ("peak_A", "mass", "mean_e", "min_A", "max_e"):  # dof layouts differ between two meshes in parallel
        assert np.isclose(fs.summary[key], lu.summary[key], rtol=1e-7, atol=1e-9), key
    assert fs.model.steady_system().solver.iterative
    finer = _square_steady(32, monkeypatch, iterative=True)
    assert 1 < fs.summary["linear_iterations"] and finer.summary["linear_iterations"] < 1.5 * fs.summary["linear_iterations"]
    assert finer.summary["peak_memory_MB_per_rank"] > 0


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_a_direct_coupled_solve_leaves_no_option_behind():
    """Options nobody reads are reported at exit by Debian 13's PETSc, on stdout (they broke
    the last line of a run): a radial steady system adds none to the database."""
    from petsc4py import PETSc

    before = set(PETSc.Options().getAll())
    model = Model(get_geometry("sphere"), Parameters(), 20, comm=MPI.COMM_SELF)
    model.steady_system().time_step_solver()
    assert set(PETSc.Options().getAll()) == before
