"""The public Python API (Case, run, Result) and a geometry added as one class
(the ellipse: geometry/ellipse.py), end to end."""

import os

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_halo import GEOMETRIES, Case, Parameters, Result, run
from dolfinx_halo.geometry.ellipse import Ellipse
from dolfinx_halo.geometry.radial import R_MIN
from dolfinx_halo.studies.judge import judge_folder

HALO = Parameters(alpha=0.1, Gamma=2.5, V0=1.0, M=0.0, B=0.0, nu=1.0)


def test_run_returns_the_answer_with_its_profile_and_summary(tmp_out):
    here = set(os.listdir("."))
    result = run(Case(geometry="sphere", cells=80, steady=True, params=HALO), log=lambda *a: None)
    assert isinstance(result, Result) and result.status == "steady" and not result.failed_checks
    assert set(os.listdir(".")) == here  # no folder given: no files
    s = result.summary
    # mean A = 3 V0 / Gamma exactly in the continuum: 2.2e-5 off at 80 cells (1 and 2 ranks; 9e-7 at 400)
    assert s["solver"] == "newton" and s["residual"] < 1e-10 and abs(s["mean_A"] - 1.2) < 1e-4
    if MPI.COMM_WORLD.rank == 0:
        r, A = result.profile["r"], result.profile["A"]
        # a steady radial state on the graded mesh: [R_MIN, 1], cells of 1/80 from r ~ 0.4 on
        assert isinstance(A, np.ndarray) and np.isclose(r[0], R_MIN) and r[-1] == 1 and 0.9 / 80 < r[-1] - r[-2] <= 1 / 80
        assert np.isclose(A.max(), s["peak_A"]) and 0.4 < r[np.argmax(A)] < 0.6  # the halo's shell
    # the same case with a folder writes the run files, and the model holds the state to go on from
    out = os.path.join(tmp_out, "api")
    again = run(Case(geometry="sphere", cells=80, steady=True, params=HALO), out, model=result.model,
                log=lambda *a: None)
    assert again.summary["newton_iterations"] <= 1  # from the state the model held
    assert {"summary.json", "profile.csv", "case.json", "paraview.xdmf"} <= set(os.listdir(out))


@pytest.mark.one_process(reason="no run")
def test_a_geometry_is_one_class():
    """The ellipse brings its mesh, its normal boundary velocity and its closed-form
    influx; all else (operators, profile, checks, refinement policy) is the base class's."""
    ellipse = GEOMETRIES["ellipse"]
    own = {name for name, value in vars(Ellipse).items() if callable(value)}
    assert isinstance(ellipse, Ellipse) and own <= {"__init__", "identity", "create_mesh", "radius", "inward",
                                                    "mean_influx"}
    assert abs(Ellipse("circle", "", 1.0, 1.0).mean_influx(1.0) - 2.0) < 1e-12  # the unit disk: d V0


def test_steady_state_on_the_ellipse_passes_its_checks_and_the_judge(tmp_out):
    out = os.path.join(tmp_out, "ellipse")
    result = run(Case(geometry="ellipse", cells=16, steady=True, params=HALO, stability=False), out,
                 log=lambda *a: None)
    assert result.status == "steady", result.message
    model, s = result.model, result.summary
    # the influx through the (polygonal) boundary against the ellipse's closed form, and the steady mean
    # A = mean influx / Gamma (B = 0); measured on 1 and 2 ranks: 4.3e-4, 1.1e-3 (the volume), 8.4e-4
    f = model.functionals
    influx = model.geometry.mean_influx(1.0)
    assert abs(f.integrate("influx_A") / f.volume / influx - 1) < 2e-3
    assert abs(f.volume / (np.pi * 0.6) - 1) < 5e-3
    assert abs(s["mean_A"] / (influx / HALO.Gamma) - 1) < 4e-3
    assert s["geometry"] == "ellipse" and 0.1 < s["peak_r"] < 0.9
    if MPI.COMM_WORLD.rank == 0:
        assert judge_folder(out) == ("ok", "")


@pytest.mark.one_process(reason="no run")
def test_cases_and_parameters_are_frozen_and_the_studies_are_importable():
    import dataclasses

    from dolfinx_halo import bench, boundaries, merge, open_run, phase, stress, sweep  # noqa: F401

    case = Case(geometry="sphere", cells=40, steady=True, params=HALO)
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.cells = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.params.Gamma = 3.0
    with pytest.raises(ValueError, match="exactly one of --T or --steady"):  # a Case is validated when made
        Case(geometry="sphere", cells=40)
    with pytest.raises(ValueError, match="cells must be >= 2"):
        dataclasses.replace(case, cells=1)
    with pytest.raises(ValueError, match="V0 must be > 0"):  # validated at construction, replace() too
        dataclasses.replace(case.params, V0=-1.0)
    varied = dataclasses.replace(case, params=dataclasses.replace(case.params, Gamma=3.0))
    assert varied.params.Gamma == 3.0 and case.params.Gamma == 2.5
    with pytest.raises(ImportError):
        from dolfinx_halo import no_such_function  # noqa: F401


def test_open_run_reads_a_run_folder_back_into_its_result(tmp_out):
    import json

    from dolfinx_halo import open_run

    out = os.path.join(tmp_out, "open")
    result = run(Case(geometry="sphere", cells=40, steady=True, params=HALO, stability=False), out,
                 log=lambda *a: None)
    again = open_run(out)
    with open(os.path.join(out, "summary.json")) as f:
        assert again.summary == json.load(f)
    assert again.summary["peak_A"] == result.summary["peak_A"] and again.summary["cells"] == result.summary["cells"]
    assert again.status == result.status == "steady" and again.case == result.case
    assert again.residual == result.residual and again.checks == result.checks
    # the facts summary.json holds (rank 0's: another rank's solve clock differs)
    mine = {k: v for k, v in result.facts().items() if k != "solve_wall_s"}
    assert {k: v for k, v in again.facts().items() if k != "solve_wall_s"} == mine
    if MPI.COMM_WORLD.rank == 0:
        assert set(again.profile) == set(result.profile)
        assert np.array_equal(again.profile["A"], result.profile["A"])  # written with 17 digits


@pytest.mark.one_process(reason="the README's example runs on one process")
def test_the_readme_python_example_runs_as_written(tmp_path, monkeypatch):
    """The code block of README.md's 'From Python' section, executed as it is written."""
    from conftest import ROOT

    text = open(os.path.join(ROOT, "README.md")).read()
    section = text[text.index("## From Python"):]
    code = section[section.index("```python") + len("```python"):]
    code = code[:code.index("```")]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    namespace = {}
    exec(compile(code, "README.md: From Python", "exec"), namespace)
    points = namespace["points"]
    assert [p.params["Gamma"] for p in points] == [1.5, 2.0, 2.5, 3.0]
    assert all(p.steady for p in points), [(p.status, p.how) for p in points]
    # mean A = 3 V0 / Gamma in every steady state: the halo peaks rise as Gamma falls
    peaks = [p.peak_A for p in points]
    assert peaks == sorted(peaks, reverse=True)
    assert (tmp_path / "sweep.png").stat().st_size > 0 and (tmp_path / "results" / "halo" / "summary.json").exists()


@pytest.mark.one_process(reason="no run")
def test_open_run_reads_an_older_folder_under_todays_key_names(tmp_path):
    """summary.json had 'center_A' before the one spelling of centre: open_run gives 'centre_A'."""
    import json

    from dolfinx_halo import open_run

    (tmp_path / "summary.json").write_text(json.dumps({"status": "steady", "center_A": 1.25, "peak_A": 1.5}))
    again = open_run(str(tmp_path))
    assert again.summary["centre_A"] == 1.25 and "center_A" not in again.summary and again.profile is None


@pytest.mark.slow  # 18 s: the quick tier keeps the sweep and open_run
@pytest.mark.one_process(reason="COMM_SELF studies")
def test_the_studies_are_functions_of_cases_that_leave_no_files(tmp_path, monkeypatch):
    """stress, phase and boundaries from Python return their summaries; given no folder
    they leave none (their work folder is temporary)."""
    import tempfile

    from dolfinx_halo import boundaries, phase, stress

    made, mkdtemp = [], tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda **kw: made.append(mkdtemp(dir=str(tmp_path), **kw)) or made[-1])
    quiet = lambda *a, **k: None  # noqa: E731
    case = Case(geometry="sphere", cells=30, steady=True, params=HALO, stability=False)
    s = stress(points=2, seed=2, comm=MPI.COMM_SELF, log=quiet)
    assert s["points"] == 2 and sum(s["counts"].values()) == 2 and s["silent_failures"] == 0
    s = phase(case, [0.1], [1.0, 2.5], [0.5, 1.0], comm=MPI.COMM_SELF, log=quiet)
    assert s["points"] == 4 and s["panels"]["0.1"]["shell"] >= 1  # (Gamma, V0) = (2.5, 1): the halo
    s, rows = boundaries(case, box=((1.0, 4.0), (0.3, 2.0)), grid_points=3, finer=0, comm=MPI.COMM_SELF, log=quiet)
    assert s["points"] == len(rows) > 0 and s["curves"]
    assert len(made) == 3 and all(m.startswith(str(tmp_path)) for m in made)  # each worked in one ...
    assert list(tmp_path.iterdir()) == []  # ... and removed it
