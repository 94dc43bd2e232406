"""Rank-count independence: the same run on COMM_WORLD and on one process.
Meaningful under ``mpirun -n 2 python -m mpi4py -m pytest``; the serial CLI test
below runs ``mpirun -n 2`` itself so that the plain suite checks it too."""

import numpy as np
import pytest
from mpi4py import MPI

from conftest import cli_profiles
from dolfinx_halo.case import Case
from dolfinx_halo.evaluation import radial_profile
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.model.timestep import step_size


def profile_on(comm, p):
    model = Model(get_geometry("sphere"), p, 64, comm=comm)
    run_strategy(model, "transient", dt=step_size(model, cfl=4.0), T=3.0)
    return radial_profile({"A": model.A, "e": model.e}), model.functionals.diagnostics()


@pytest.mark.compares_ranks
def test_world_equals_single_process():
    p = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=1.0)
    world, world_diag = profile_on(MPI.COMM_WORLD, p)
    single, single_diag = profile_on(MPI.COMM_SELF, p)
    if MPI.COMM_WORLD.rank == 0:
        for key in ("r", "A", "e"):
            assert np.allclose(world[key], single[key], rtol=1e-10, atol=1e-10), key
    assert np.isclose(world_diag["mass"], single_diag["mass"], rtol=1e-12)


@pytest.mark.parametrize("mesh_kind", ["uniform", "graded"])
def test_a_radial_mesh_has_its_two_ends_on_any_number_of_ranks(mesh_kind):
    """ds is the inner end and R = 1 only: dolfinx 0.9 without ghost cells took the vertex
    between two ranks for an end too (the graded mesh's balances were 33 % off on 2 ranks)."""
    from dolfinx import fem

    geometry = get_geometry("sphere").meshed(mesh_kind)
    mesh = geometry.create_mesh(MPI.COMM_WORLD, 80)
    ops = geometry.operators(mesh, 1)
    ends, outer = (mesh.comm.allreduce(fem.assemble_scalar(fem.form(f * ops.ds)), op=MPI.SUM)
                   for f in (1.0 + 0.0 * ops.r, ops.inflow))
    assert np.isclose(ends, 2.0) and np.isclose(outer, 1.0), (ends, outer)


@pytest.mark.compares_ranks
def test_a_graded_steady_state_is_rank_count_independent():
    p = Parameters(alpha=0.0, M=0.0, B=0.0, Gamma=1.0, V0=1.1 / 3, nu=1.0)  # A ~ r^(-3/11)
    states = []
    for comm in (MPI.COMM_WORLD, MPI.COMM_SELF):
        model = Model(get_geometry("sphere").meshed("graded"), p, 80, comm=comm)
        assert run_strategy(model, "newton", stability=False).found
        states.append(radial_profile({"A": model.A}))
    if MPI.COMM_WORLD.rank == 0:
        assert np.allclose(states[0]["A"], states[1]["A"], rtol=1e-8), "graded A differs with the ranks"


@pytest.mark.slow
@pytest.mark.serial
def test_mpirun_two_ranks_gives_the_serial_profile(tmp_path):
    args = ["solve", "--geometry", "cylinder", "--alpha", "0.1", "--Gamma", "2.5", "--V0", "1",
            "--M", "0", "--B", "0.2", "--nu", "1", "--cells", "80", "--T", "2"]
    profiles = cli_profiles(args, tmp_path)
    for key in ("r", "A", "e", "V", "sigma_total"):
        assert np.allclose(profiles[1][key], profiles[2][key], rtol=1e-9, atol=1e-9), key


@pytest.mark.compares_ranks
def test_sweep_split_across_ranks_equals_serial():
    """A sweep's continuation paths go to the ranks as they come free (one COMM_SELF
    model each), gathered in order: the same paths, so the same steady states to the
    last digits, on every rank as on one process."""
    from dolfinx_halo.studies.sweep import sweep

    points = [Parameters(alpha=0.1, Gamma=G, V0=1.0) for G in (0.4, 1.0, 2.5, 10.0, 0.7)]
    case = Case(geometry="sphere", mesh=get_geometry("sphere").mesh_kind, cells=30, steady=True, params=points[0],
                diagnose=False)
    paths = [[0, 1], [2, 3], [4]]
    split = sweep(case, points, comm=MPI.COMM_WORLD, chains=paths)
    alone = sweep(case, points, comm=MPI.COMM_SELF, chains=paths)
    assert [r.params for r in split] == [p.as_dict() for p in points]
    for a, b in zip(split, alone):
        assert a.steady and b.steady and a.location == b.location
        assert np.isclose(a.peak_A, b.peak_A, rtol=1e-12) and np.isclose(a.centre_A, b.centre_A, rtol=1e-12,
                                                                         equal_nan=True)
        assert a.how == b.how and a.steps == b.steps


@pytest.mark.compares_ranks
def test_a_fit_and_its_bootstrap_are_the_same_on_every_rank_as_alone():
    """The fit's local searches and the bootstrap's refits are the scheduler's jobs (each rank holds
    the problem, each job starts from its seeds): the estimates and the spread on all ranks are the
    ones one process finds (measured: the estimates to the last bit, the spread to 1e-12; 6e-10 and
    1.3e-9 when each job went on from what its rank had solved before)."""
    from dolfinx_halo.studies.fit import bootstrap, fit, synthetic_profile

    truth = Parameters(alpha=0.1, Gamma=2.5, V0=1.0)
    data = synthetic_profile(truth, points=30, noise=0.03, scale=250.0, seed=1, cells=200)
    results = [fit([data], "sphere", ["Gamma", "V0"], base=truth, cells=60, starts=2, profile_intervals=False,
                   comm=comm) for comm in (MPI.COMM_WORLD, MPI.COMM_SELF)]
    for name in ("Gamma", "V0"):
        assert np.isclose(results[0].estimates[name], results[1].estimates[name], rtol=1e-12, atol=0), name
    spreads = [bootstrap(r, refits=4, seed=3, comm=comm) for r, comm in zip(results, (MPI.COMM_WORLD, MPI.COMM_SELF))]
    assert spreads[0]["refits"] == spreads[1]["refits"] == 4
    for name in ("Gamma", "V0"):
        assert np.isclose(spreads[0]["relative_std"][name], spreads[1]["relative_std"][name], rtol=1e-9, atol=0), name
