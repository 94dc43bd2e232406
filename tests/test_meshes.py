"""The same forms on 2D and 3D meshes: the disk and ball against the exact
alpha = 0 radial solution, and rank-count independence of a 2D run."""

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from conftest import cli_profiles
from dolfinx_halo.evaluation import evaluate
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.model import Model
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.driver import run_strategy
from dolfinx_halo.model.timestep import step_size


def alpha0_error(geometry, cells):
    p = Parameters(alpha=0.0, M=0.0, Gamma=1.5, V0=0.2, B=0.5)
    model = Model(get_geometry(geometry), p, cells)
    if geometry == "ball":  # the pseudo-time loop: the 3D coupled Jacobian is costly to factorise
        # found: the coarse ball may fail a resolution check (it is 'unresolved'); the error is measured
        assert run_strategy(model, "pseudo-time", dt=step_size(model, 4.0), tol=1e-8, T_max=300).found
    else:
        assert run_strategy(model, "newton", stability=False).found
    d = model.geometry.dim
    x = ufl.SpatialCoordinate(model.mesh)
    r = ufl.sqrt(ufl.dot(x, x))
    c = p.B / (p.Gamma - d * p.V0)
    exact = c + (1 - c) * r ** (p.Gamma / p.V0 - d)
    err = fem.form((model.A - exact) ** 2 * ufl.dx)
    return np.sqrt(model.comm.allreduce(fem.assemble_scalar(err), op=MPI.SUM))


@pytest.mark.parametrize("geometry, cells", [("disk", (8, 16)), pytest.param("ball", (4, 6), marks=pytest.mark.slow)])
def test_disk_and_ball_match_the_exact_radial_solution(geometry, cells):
    coarse, fine = (alpha0_error(geometry, n) for n in cells)
    order = np.log(coarse / fine) / np.log(cells[1] / cells[0])
    assert order > 1.5, f"{geometry}: errors {coarse:.3g} -> {fine:.3g}, order {order:.2f}"
    assert fine < (5e-3 if geometry == "disk" else 4e-2)


def square_state(comm):
    p = Parameters(alpha=0.1, Gamma=2.5, V0=1.0)
    model = Model(get_geometry("square"), p, 16, comm=comm)
    run_strategy(model, "transient", dt=step_size(model, 1.0), T=0.5)
    points = np.array([[x, y, 0.0] for x in (0.1, 0.3, 0.5, 0.77) for y in (0.2, 0.5, 0.9)])
    return evaluate({"A": model.A, "e": model.e, "V": model.V}, points), model.functionals.diagnostics()


@pytest.mark.compares_ranks
def test_square_run_is_rank_count_independent():
    world, world_diag = square_state(MPI.COMM_WORLD)
    single, single_diag = square_state(MPI.COMM_SELF)
    for key in ("A", "e", "V"):
        assert np.allclose(world[key], single[key], rtol=1e-7, atol=1e-8), key
    assert np.isclose(world_diag["mass"], single_diag["mass"], rtol=1e-8)


@pytest.mark.slow
@pytest.mark.serial
def test_square_solve_under_mpirun_matches_serial(tmp_path):
    args = ["solve", "--geometry", "square", "--cells", "16", "--T", "0.5"]
    profiles = cli_profiles(args, tmp_path)
    for key in ("A", "e", "V"):
        assert np.allclose(profiles[1][key], profiles[2][key], rtol=1e-7, atol=1e-8), key


@pytest.mark.one_process(reason="COMM_SELF models only")
def test_compiling_a_form_changes_no_argument_made_before(tmp_path):
    """The root of demo_merge's cold-cache crash: dolfinx 0.5's FFCx replaced a mesh's
    coordinate element at the first compile on it (a cache miss), so an Argument made
    before hashed differently from one made after. Meshes are settled at creation."""
    import inspect

    from dolfinx_halo.compat import function_space

    for name in ("sphere", "square", "quarter_square"):
        mesh = get_geometry(name).create_mesh(MPI.COMM_SELF, 4)
        V = function_space(mesh, 1)
        before = ufl.TestFunction(V)
        jit = "jit_options" if "jit_options" in inspect.signature(fem.form).parameters else "jit_params"
        fem.form(before * ufl.dx(domain=mesh, metadata={"quadrature_degree": 7}),
                 **{jit: {"cache_dir": str(tmp_path / name)}})  # a cold cache: a compile
        after = ufl.TestFunction(V)
        assert hash(before) == hash(after) and repr(before) == repr(after)
        fem.form((before + after) * ufl.dx(domain=mesh))  # one argument, not two


def test_smoothed_maximum_finds_a_peak_between_samples():
    from dolfinx_halo.evaluation import smoothed_maximum

    r = np.linspace(0.0, 1.0, 201)
    m = 1.49 - 11.7 * (r - 0.5213) ** 2 + 3.0 * (r - 0.5213) ** 3
    value, where = smoothed_maximum(r, m, 0.1)
    assert abs(where - 0.5213) < 1e-4 and abs(value - 1.49) < 1e-7
    assert smoothed_maximum(r, -r, 0.1) == (0.0, 0.0)  # a maximum at an end is the sample


def test_round_droplet_peak_is_the_shell_mean_maximum():
    """The disk's peak is the maximum of the circular mean of A (it converges in h), the
    largest node value beside it; both agree with a radial field sampled on the mesh."""
    model = Model(get_geometry("disk"), Parameters(), 16)
    x = model.Q.tabulate_dof_coordinates()
    r = np.linalg.norm(x[:, :2], axis=1)
    model.A.x.array[:] = 1.0 + np.exp(-((r - 0.5) / 0.2) ** 2)
    peak = model.geometry.peak(model.A)
    assert peak["peak_definition"] == "shell mean"
    assert abs(peak["peak_r"] - 0.5) < 5e-3 and abs(peak["peak_A"] - 2.0) < 2e-2  # P1 interpolation: h^2 A'' / 8
    assert peak["peak_A_node"] >= peak["peak_A"]


def test_a_mesh_peak_is_the_local_fit_and_converges_where_the_node_maximum_does_not():
    """A Gaussian bump (height 1 above 1, at r = 0.19805 from the square's centre): the local
    quadratic fit's peak converges in h (measured: A off 8.7e-3, 6.8e-4, 3.4e-5 and R 3.3e-4,
    4.6e-5, 6e-6 at 16, 32, 64 cells); the largest node's R is off by 8e-3 at 32 cells."""
    centre = np.array([0.5 + 0.1937, 0.5 + 0.0413])
    errors = []
    for cells in (16, 32, 64):
        model = Model(get_geometry("square"), Parameters(), cells)
        x = model.Q.tabulate_dof_coordinates()
        model.A.x.array[:] = 1 + np.exp(-((x[:, 0] - centre[0]) ** 2 / 0.02 + (x[:, 1] - centre[1]) ** 2 / 0.05))
        peak = model.geometry.peak(model.A)
        assert peak["peak_definition"] == "local fit"
        errors.append((abs(peak["peak_A"] - 2.0), abs(peak["peak_r"] - np.hypot(*(centre - 0.5)))))
    assert errors[2][0] < 1e-4 and errors[2][1] < 2e-5
    assert errors[0][0] > errors[1][0] > errors[2][0] and errors[0][1] > errors[1][1] > errors[2][1]


def test_the_ball_takes_p1_velocity_by_default_and_the_disk_p2():
    from dolfinx_halo.case import Case

    assert Case(geometry="ball", cells=4, steady=True).velocity_degree() == 1
    assert Case(geometry="disk", cells=4, steady=True).velocity_degree() == 2
    assert Case(geometry="ball", cells=4, steady=True, vdegree=2).velocity_degree() == 2


def test_a_p1_state_moves_exactly_between_square_meshes_on_any_partition():
    """transfer_p1 by point evaluation: a linear field moves from 16 to 32 cells, and onto a mesh
    refined toward a mirror corner (whose boundary points the cell search can miss), exactly."""
    from dolfinx_halo.compat import refine_cells
    from dolfinx_halo.evaluation import transfer_p1

    coarse = Model(get_geometry("quarter_square"), Parameters(), 16)
    x = coarse.Q.tabulate_dof_coordinates()
    coarse.A.x.array[:] = 1.0 + 2.0 * x[:, 0] - 3.0 * x[:, 1]
    mesh = coarse.mesh
    for _ in range(6):  # refined toward the corner (1/2, 1/2), where the mirror lines meet
        n = mesh.topology.index_map(2).size_local
        from dolfinx import mesh as dmesh
        mid = dmesh.compute_midpoints(mesh, 2, np.arange(n, dtype=np.int32))
        mesh = refine_cells(mesh, np.flatnonzero(np.linalg.norm(mid[:, :2] - 0.5, axis=1) < 0.1))
    for target in (Model(get_geometry("quarter_square"), Parameters(), 32),
                   Model(get_geometry("quarter_square"), Parameters(), 16, mesh=mesh)):
        transfer_p1(coarse.A, target.A)
        y = target.Q.tabulate_dof_coordinates()
        gap = np.max(np.abs(target.A.x.array - (1.0 + 2.0 * y[:, 0] - 3.0 * y[:, 1])), initial=0.0)
        assert target.comm.allreduce(gap, op=MPI.MAX) < 1e-12


@pytest.mark.one_process(reason="formulas only")
@pytest.mark.parametrize("mesh", ["graded", "uniform", "focused"])
def test_the_radial_memory_estimate_is_an_upper_one_without_making_huge_meshes(mesh):
    g = get_geometry("sphere").meshed(mesh)
    for cells in (1000, 150_000, 400_000):  # beyond 100 000 cells the nodes are not made
        exact = 2 * (len(g.nodes(cells)) - 1) + 1 + 2 * (len(g.nodes(cells)) - 1 + 1)
        assert exact <= g.estimated_unknowns(cells, 1, 2) <= 1.01 * exact
