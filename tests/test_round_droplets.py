"""Round droplets beyond the whole disk and ball: the disk's quarter (mirror lines), the
ball on its meridian (axisymmetric operators), radial droplets of another radius, and
demo_merge's two halos laid out in them."""

import pathlib

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo.case import Case
from dolfinx_halo.geometry import get_geometry
from dolfinx_halo.io.files import read_csv
from dolfinx_halo.parameters import Parameters
from dolfinx_halo.simulation import run

HALO = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0)
quiet = lambda *a, **k: None  # noqa: E731


def steady(geometry, cells, out, **fields):
    case = Case(geometry=geometry, params=HALO, cells=cells, steady=True, stability=False, **fields)
    return run(case, str(out), comm=MPI.COMM_WORLD, log=quiet)


@pytest.mark.parametrize("geometry, d", [("half_ball_axisymmetric", 3), ("quarter_disk", 2)])
def test_a_reduced_round_droplet_keeps_the_exact_volume_means(geometry, d, tmp_out):
    """mean A = d V0 / Gamma and mean e = 1 + d V0 e_b hold for any alpha: the volume
    element 2 pi rho of the meridian, and the mirror lines that carry no flux."""
    s = steady(geometry, 16, tmp_out).summary
    assert s["status"] == "steady" and s["dimension"] == d
    assert s["mean_A"] == pytest.approx(d * 1.0 / 2.5, rel=1e-3)
    assert s["mean_e"] == pytest.approx(1.0 + d, rel=1e-3)


def axis_gap(ax, sphere):
    """The L2 distance over R in [0, 1] of A along the axis between two steady runs' folders."""
    a, s = read_csv(str(ax / "profile.csv")), read_csv(str(sphere / "profile.csv"))
    gap = a["A"] - np.interp(a["r"], s["r"], s["A"])
    return np.sqrt(np.trapz(gap ** 2, a["r"]))


@pytest.mark.parametrize("cells, l2", [(32, 4e-3), pytest.param(128, 1e-3, marks=pytest.mark.slow)])
def test_the_axisymmetric_ball_has_the_sphere_reductions_halo(cells, l2, tmp_out):
    """The meridian's steady halo against the 1D sphere reduction (demo_ball's case): the
    peak (shell mean) within 1e-3 in A and R, the profile of A along the axis within ``l2``
    in L2 (measured: 16, 32, 64, 128 cells: peak A off by 1.9e-4, 3.6e-5, 2.9e-5, 1.8e-5,
    R by 9.5e-4, 2.5e-4, 1.5e-4, 1.5e-4; L2 5.6e-3, 3.0e-3, 1.5e-3, 4.9e-4)."""
    out = pathlib.Path(tmp_out)
    ax = steady("half_ball_axisymmetric", cells, out / "ax")
    sphere = steady("sphere", 400, out / "sphere")
    assert ax.summary["peak_definition"] == "shell mean"
    assert abs(ax.summary["peak_A"] - sphere.summary["peak_A"]) < 1e-3
    assert abs(ax.summary["peak_r"] - sphere.summary["peak_r"]) < 1e-3
    if MPI.COMM_WORLD.rank == 0:
        assert axis_gap(out / "ax", out / "sphere") < l2


def test_a_radial_droplet_of_radius_one_half(tmp_out):
    """The sphere of radius 1/2: its mesh ends at R = 1/2, the boundary supply is d V0 / R
    per volume, so mean A = d V0 / (R Gamma) = 2.4 and mean e = 1 + d V0 / R = 7."""
    s = steady("sphere", 200, tmp_out, extent=(0.5,)).summary
    assert s["status"] == "steady"
    assert s["mean_A"] == pytest.approx(2.4, rel=1e-3) and s["mean_e"] == pytest.approx(7.0, rel=1e-3)
    assert 0.0 < s["peak_r"] < 0.5


def test_the_quarter_disks_arc_assembles_and_its_cut_lines_are_mirrors():
    """Boundary facets: the arc's carry the boundary data (also after a refinement, whose
    new nodes are moved onto the circle), the cut lines' only V.n = 0."""
    from dolfinx_halo.compat import cell_geometry_dofs
    from dolfinx_halo.model.model import Model

    g, comm = get_geometry("quarter_disk"), MPI.COMM_WORLD
    for doublings in (0, 1):
        mesh = g.family_mesh(comm, 8, doublings)
        model = Model(g, HALO, 8 * 2 ** doublings, mesh=mesh)
        facets = model.outer_facets
        mesh.topology.create_connectivity(2, 0)
        mesh.topology.create_connectivity(1, 0)
        cells = cell_geometry_dofs(mesh)  # P1: a cell's geometry nodes in the order of its vertices
        node = np.empty(mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts, dtype=int)
        node[mesh.topology.connectivity(2, 0).array.reshape(len(cells), 3)] = cells
        vertices = np.concatenate([mesh.topology.connectivity(1, 0).links(f) for f in facets] or [[]]).astype(int)
        radii = np.linalg.norm(mesh.geometry.x[node[vertices]], axis=1)
        on_circle = comm.allreduce(bool(np.allclose(radii, 1.0, atol=1e-12)), op=MPI.LAND)  # every rank asserts
        assert on_circle and comm.allreduce(len(facets), op=MPI.SUM) >= 8


def test_two_halos_in_round_droplets_are_the_small_profile_at_the_distance(tmp_out):
    """demo_merge's initial state in the quarter disk and the meridian: A at a node inside
    a small droplet is the small radial profile at its distance from that droplet's centre,
    1 elsewhere."""
    from dataclasses import replace

    from dolfinx_halo.model.model import Model
    from dolfinx_halo.studies.merge import MERGE_CASE, round_overrides
    from dolfinx_halo.studies.merge.run import small_case, small_state, two_halos
    from dolfinx_halo.io.checkpoint import read_fields

    for geometry in ("disk", "ball"):
        case = replace(MERGE_CASE, **round_overrides({"geometry": geometry, "cells": 8}))
        small = small_case(case)
        assert small.geometry == {"disk": "cylinder", "ball": "sphere"}[geometry] and small.extent == (0.5,)
        path = small_state(case, str(pathlib.Path(tmp_out) / geometry), MPI.COMM_WORLD, quiet)
        model = Model(case.geometry_object(), case.params, case.cells)
        two_halos(path, case)(model)
        data = read_fields(path, MPI.COMM_WORLD)
        r, A = data["A"][0][:, 0], data["A"][1][:, 0]
        x = model.Q.tabulate_dof_coordinates()
        dist = np.linalg.norm(x - np.array([0.5, 0.0, 0.0]), axis=1)
        inside = dist <= 0.5
        order = np.argsort(r)
        assert np.allclose(model.A.x.array[inside], np.interp(dist[inside], r[order], A[order]))
        assert np.all(model.A.x.array[~inside] == 1.0)


def test_demo_merge_takes_a_round_droplet_to_its_reduction():
    """--geometry disk / ball name the droplet; the scene's Case is its reduction's, at the
    reduction's cells and rtol unless given (no Case of the whole 3D ball at 32 cells is made:
    its memory check would refuse it)."""
    from dolfinx_halo import scenes

    module = scenes.load("demo_merge")
    disk = scenes.scene_case(module, geometry="disk")
    assert (disk.geometry, disk.cells, disk.rtol) == ("quarter_disk", get_geometry("disk").merge_family["cells"], 1e-4)
    ball = scenes.scene_case(module, quick=True, geometry="ball", cells=12)
    assert (ball.geometry, ball.cells, ball.rtol) == ("half_ball_axisymmetric", 12, 1e-5)
    assert scenes.scene_case(module, quick=True, geometry="ball").cells == get_geometry("ball").merge_family["quick"]
    assert get_geometry("half_ball_axisymmetric").merge_family["rtol_factor"] == 2.0  # its reduction: the same family
    assert scenes.scene_case(module, geometry="square").geometry == "square"  # the whole square, as before
    assert scenes.scene_case(module) == module.SCENE


def test_the_meridians_shell_mean_weights_by_the_sphere(tmp_out):
    """The mean over the sphere of radius R of z^2 is R^2 / 3 (sampled on the meridian
    with weights sin(theta)); an equal-weight mean of the half circle would give R^2 / 2."""
    from dolfinx import fem

    from dolfinx_halo.evaluation import shell_means
    from dolfinx_halo.model.model import Model

    g = get_geometry("ball_axisymmetric")
    model = Model(g, HALO, 16)
    u = fem.Function(model.Q)
    u.interpolate(lambda x: x[0] ** 2)
    radii = np.array([0.3, 0.6, 0.9])
    means = shell_means(u, g.centre_point, radii, *g.shell_directions())
    assert np.allclose(means, radii ** 2 / 3, rtol=2e-2)


def test_one_merge_run_in_the_quarter_disk(tmp_out):
    """The disk's merge end to end on the family's first mesh (32 cells, shipped: the same mesh
    on both releases; at 16 cells each release's gmsh makes its own), one run: the small
    cylinder's halo copied, the run and the merged steady state backed, the relaxation time the
    scene's first (1.030866) near its limit 1.0295, the centre event found on the mirror line
    (the line the tracker reads: its nodes are the mesh's; 5.153 on this mesh, which moves it like
    ln(1/h): graded meshes give 5.616)."""
    from dataclasses import replace

    from dolfinx_halo.io import progress
    from dolfinx_halo.studies.merge import MERGE_CASE, round_overrides
    from dolfinx_halo.studies.merge.run import merge_run

    case = replace(MERGE_CASE, **round_overrides({"geometry": "disk", "cells": 16}))
    mesh = case.geometry_object().family_mesh(MPI.COMM_WORLD, 32, 0)  # shipped: one mesh on both releases
    with progress.silenced():
        m = merge_run(case, str(pathlib.Path(tmp_out) / "merge"), MPI.COMM_WORLD, quiet, mesh=mesh)
    assert m.status == "completed" and m.steady_status == "steady"
    assert abs(m.relaxation_time - 1.030866) < 2e-5  # measured 1.0308665 (the scene's first run)
    assert abs(m.relaxation_time - 1.0295) < 0.002  # the scene's limit: this run's space error is 0.0014
    assert abs(m.centre_event - 5.1531) < 0.01  # measured 5.15307


def test_one_merge_run_in_the_ball(tmp_out):
    """The ball's merge on the meridian half disk (the family's first mesh, 24 cells): the small
    sphere's halo copied, the run and the merged state backed; the relaxation time the one the
    scene's family starts from (0.692545, docs/benchmarks.md), the scene's limit 0.69307 near it."""
    from dataclasses import replace

    from dolfinx_halo.io import progress
    from dolfinx_halo.studies.merge import MERGE_CASE, round_overrides
    from dolfinx_halo.studies.merge.run import merge_run

    case = replace(MERGE_CASE, **round_overrides({"geometry": "ball", "cells": 24}))
    mesh = case.geometry_object().family_mesh(MPI.COMM_WORLD, 24, 0)
    with progress.silenced():
        m = merge_run(case, str(pathlib.Path(tmp_out) / "ball"), MPI.COMM_WORLD, quiet, mesh=mesh)
    assert m.status == "completed" and m.steady_status == "steady"
    assert abs(m.relaxation_time - 0.692545) < 2e-5  # measured 0.6925448
    assert abs(m.relaxation_time - 0.69307) < 1e-3  # the scene's limit (its 24-cell run is 5e-4 off)
    assert abs(m.centre_event - 5.863) < 0.01  # measured 5.86297


@pytest.mark.serial
def test_solve_on_the_axisymmetric_ball_from_the_command_line(tmp_path):
    """`solve --geometry ball_axisymmetric`: a single steady state on the meridian half disk,
    its files for ParaView, the peak of the ball's halo (demo_ball's case: 1.49 at 0.52)."""
    import json

    from conftest import run_cli

    proc = run_cli("solve", "--geometry", "ball_axisymmetric", "--alpha", "0.1", "--Gamma", "2.5", "--V0", "1",
                   "--nu", "1", "--cells", "12", "--steady", "--no-stability", "--out", tmp_path / "ax", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "ax" / "summary.json").read_text())
    assert s["geometry"] == "ball_axisymmetric" and s["dimension"] == 3 and s["status"] == "steady"
    assert abs(s["peak_A"] - 1.49) < 0.01 and abs(s["peak_r"] - 0.521) < 0.01
    assert (tmp_path / "ax" / "fields.xdmf").exists() and (tmp_path / "ax" / "paraview.xdmf").exists()


@pytest.mark.one_process(reason="COMM_SELF meshes")
@pytest.mark.parametrize("cells", [24, 32])
def test_the_shipped_coarse_meshes_are_the_graded_quarter_disk(cells):
    """The round merges' families start from shipped meshes (geometry/shipped.py): both releases
    compute on one mesh. Each is the quarter of the unit disk; with the gmsh that made it, it is
    that gmsh's mesh (other gmsh versions make other meshes: why they are shipped)."""
    import gmsh

    from dolfinx_halo.geometry import shipped
    from dolfinx_halo.geometry.gmsh import disk_shape, gmsh_mesh, graded_size

    with np.load(shipped.path("quarter", cells)) as data:
        x, maker = data["x"], str(data["maker"])
    r = np.linalg.norm(x, axis=1)
    assert np.all(x >= -1e-14) and np.all(r <= 1 + 1e-12)
    on_arc = np.isclose(r, 1.0)
    assert on_arc.sum() >= 0.5 * np.pi / 2 * cells / 0.5  # the boundary cells, h / 2 along the arc
    for name in ("quarter_disk", "half_ball_axisymmetric"):
        mesh = get_geometry(name).create_mesh(MPI.COMM_SELF, cells)
        assert mesh.geometry.x.shape[0] == len(x), name  # the shipped mesh is the one used
    if not maker.startswith(f"gmsh {gmsh.__version__} "):
        pytest.skip(f"the shipped mesh was made by {maker}; this gmsh ({gmsh.__version__}) makes another "
                    "(why it is shipped): not compared with a mesh made here")
    made = gmsh_mesh(MPI.COMM_SELF, 2, 1.0 / cells, disk_shape("quarter"), graded_size(1.0 / cells))
    ours = np.array(sorted(map(tuple, np.round(x, 12))))
    theirs = np.array(sorted(map(tuple, np.round(made.geometry.x[:, :2], 12))))
    assert ours.shape == theirs.shape and np.abs(ours - theirs).max() < 1e-12
