"""The user's view: --version, progress lines and the closing
sentence, -q, cases as files (--config, TOML and case.json, options on top),
scene parameters (--set)."""

import json
import re

import pytest

from conftest import run_cli, run_main
from dolfinx_halo.io.progress import Progress
from dolfinx_halo.report import run_in_words
from dolfinx_halo.driver import RunState


pytestmark = pytest.mark.serial

HALO = ["--alpha", "0.1", "--Gamma", "2.5", "--V0", "1", "--nu", "1"]


def test_version_names_the_package_and_dolfinx():
    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("dolfinx_halo ") and "dolfinx 0." in proc.stdout


def test_a_run_ends_with_its_answer_in_words_and_q_silences_it(tmp_path):
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "100", "--steady", *HALO, "--out", tmp_path / "a")
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.strip().splitlines()[-1]
    words = re.match(r"steady state \(newton\): peak A = ([\d.]+) at R = ([\d.]+) ", last)
    # against a reference by another discretisation (P2 transport, 400 cells: peak A 1.48995 at R = 0.52067);
    # printed 1.49 (.4g) at the node R = 0.517, within a cell (1/100) of the peak
    assert words and abs(float(words[1]) - 1.48995) < 5e-4 and abs(float(words[2]) - 0.52067) < 0.01, last
    assert "linearly stable" in last
    assert str(tmp_path / "a") in last and "paraview.xdmf" in last
    quiet = run_cli("solve", "--geometry", "sphere", "--cells", "100", "--steady", *HALO, "-q",
                    "--out", tmp_path / "q")
    assert quiet.returncode == 0 and quiet.stdout.strip().splitlines()[-1].startswith("{")  # the JSON line only
    assert quiet.stderr == ""


def test_progress_lines_come_after_a_second_with_an_eta(tmp_path):
    """A run of a few seconds prints progress on stderr (a new line every LOG_EVERY s
    off a terminal); -v prints one after every step."""
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "100", "--T", "2", "--dt", "0.002", *HALO, "-v",
                   "--out", tmp_path / "v")
    assert proc.returncode == 0, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.startswith("transient: step")]
    assert len(lines) >= 999  # every step
    assert "T = 2 of 2" in lines[-1] and "ETA" in lines[-1] and "dT = 0.002" in lines[-1]
    assert proc.stdout.strip().splitlines()[-1].startswith("completed at T = 2 (transient)")


def test_progress_line_of_a_newton_run_names_its_residual():
    import io

    stream = io.StringIO()
    from dolfinx_halo.io import progress
    from mpi4py import MPI

    progress.configure(2, stream)
    try:
        p = Progress(MPI.COMM_SELF, "newton")
        p.start(None, RunState(0.0, 0, 0.0))
        p(None, RunState(0.0, 7, 0.3, residual=3.2e-5))
        p(None, RunState(0.0, 8, 0.3, final=True))
    finally:
        progress.configure(0)
    assert stream.getvalue().startswith("newton: step 7  residual 3.20e-05")
    words = run_in_words({"status": "unresolved", "failed_checks": ["positivity"], "radial": True, "peak_r": 0.1,
                      "peak_A": 2.0}, "out")
    assert words.startswith("no answer: unresolved (failed checks: positivity)")


@pytest.mark.slow
def test_a_case_from_a_toml_file_and_from_a_case_json_with_options_on_top(tmp_path):
    toml = tmp_path / "halo.toml"
    toml.write_text('geometry = "sphere"\ncells = 80\nsteady = true\n[params]\nalpha = 0.1\nGamma = 2.5\n'
                    'nu = 1.0\n')
    proc = run_cli("solve", "--config", toml, "--cells", "60", "--out", tmp_path / "t")
    assert proc.returncode == 0, proc.stderr
    case = json.loads((tmp_path / "t" / "case.json").read_text())
    assert case["cells"] == 60 and case["steady"] and case["params"]["alpha"] == 0.1  # file, then options
    # the case.json a run wrote is a config too: the same case, here with --T instead of --steady
    proc = run_cli("solve", "--config", tmp_path / "t" / "case.json", "--T", "0.5", "--Gamma", "3",
                   "--out", tmp_path / "j")
    assert proc.returncode == 0, proc.stderr
    again = json.loads((tmp_path / "j" / "case.json").read_text())
    assert again["T"] == 0.5 and not again["steady"] and again["params"]["Gamma"] == 3.0
    assert again["cells"] == 60 and again["params"]["alpha"] == 0.1
    for text, word in (('geometry = "sphere"\ncels = 3\nsteady = true\n', "cels"),
                       ('geometry = "sphere"\nsteady = true\n[params]\ngamma = 1\n', "gamma"),
                       ('geometry = "sphere"\ncells = "many"\nsteady = true\n', "cells"),
                       ('cells = 10\nsteady = true\n', "geometry")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        status, _, err = run_main("solve", "--config", bad, "--out", tmp_path / "bad")
        assert status == 2 and word in err and len(err.strip().splitlines()) == 1, text
        assert not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_scene_parameters_by_set(tmp_path):
    proc = run_cli("demo_halo", "--quick", "--set", "Gamma=2.0", "--set", "alpha=0.2", "--out", tmp_path / "h")
    assert proc.returncode == 0, proc.stderr  # a steady halo (peak A 2.122 at R 0.615)
    case = json.loads((tmp_path / "h" / "case.json").read_text())
    assert case["params"]["Gamma"] == 2.0 and case["params"]["alpha"] == 0.2
    assert proc.stdout.strip().splitlines()[-1].startswith("demo_halo: steady state (newton): ")
    for bad in ("Gama=2", "Gamma", "Gamma=abc", "Gamma=-1"):
        status, _, err = run_main("demo_halo", "--quick", "--set", bad, "--out", tmp_path / "bad")
        assert status == 2 and len(err.strip().splitlines()) == 1, (bad, err)


@pytest.fixture(scope="module")
def radial_and_square_runs(tmp_path_factory):
    """A steady sphere and a square with frames, each run once for the tests that read their files."""
    tmp_path, runs = tmp_path_factory.mktemp("runs"), {}
    for name, args in (("sphere", ["--geometry", "sphere", "--cells", "100", "--steady", *HALO]),
                       ("square", ["--geometry", "square", "--cells", "16", "--T", "1", "--output-interval", "0.5"])):
        proc = run_cli("solve", *args, "-q", "--out", tmp_path / name)
        assert proc.returncode == 0, proc.stderr
        runs[name] = tmp_path / name
    return runs


def test_paraview_index_holds_every_field_on_one_mesh_in_double_precision(radial_and_square_runs):
    import xml.etree.ElementTree as ET

    for name, folder in radial_and_square_runs.items():
        text = (folder / "paraview.xdmf").read_text()
        assert "xi:include" not in text and "XInclude" not in text
        root = ET.fromstring(text)
        (series,) = root.find("Domain").findall("Grid")
        assert series.get("CollectionType") == "Temporal"
        grids = series.findall("Grid")
        assert len(grids) == (1 if name == "sphere" else 3)  # the steady answer; T = 0, 0.5, 1
        for grid in grids:
            names = [a.get("Name") for a in grid.findall("Attribute")]
            assert names == (["A", "e", "V", "R"] if name == "sphere" else ["A", "e", "V"])
            assert grid.find("Topology") is not None and grid.find("Geometry") is not None
        floats = [d for d in root.iter("DataItem") if d.get("Format") == "HDF" and d.get("NumberType") != "Int"]
        assert floats and all(d.get("Precision") == "8" for d in floats)
        assert "nondimensional" in series.find("Information").get("Value")


def test_checkpoints_carry_the_mesh_elements_parameters_and_versions(radial_and_square_runs):
    import glob

    import h5py
    import numpy as np

    folder = radial_and_square_runs["square"]
    (path,) = glob.glob(str(folder / "checkpoints" / "ckpt_*.h5"))
    with h5py.File(path) as h5:
        assert h5.attrs["dolfinx_halo_version"] and h5.attrs["dolfinx_version"].startswith("0.")
        case = json.loads(h5.attrs["case"])
        assert case["geometry"] == "square" and case["params"]["Gamma"] == 2.5 and "nondimensional" in h5.attrs["units"]
        assert h5["mesh"].attrs["cell_type"] == "triangle" and not h5["mesh"].attrs["radial"]
        x, cells = h5["mesh/geometry"][...], h5["mesh/topology"][...]
        assert cells.shape == (16 * 16 * 4, 3) and x.shape == (17 * 17 + 16 * 16, 3)  # crossed triangles
        area = 0.5 * np.abs(np.cross(x[cells[:, 1]] - x[cells[:, 0]], x[cells[:, 2]] - x[cells[:, 0]])[:, 2])
        assert np.isclose(area.sum(), 1.0)  # the unit square, every cell once
        assert (h5["A"].attrs["element"], h5["A"].attrs["degree"], h5["V"].attrs["degree"]) == ("Lagrange", 1, 2)
        assert h5["V/values"].shape[1] == 2


@pytest.mark.slow
@pytest.mark.skipif(not (__import__("shutil").which("pvbatch") and __import__("shutil").which("Xvfb")),
                    reason="ParaView's pvbatch and Xvfb are not installed")
def test_paraview_renders_a_run_and_plot_over_line_sees_the_fields(tmp_path, radial_and_square_runs):
    import csv
    import math
    import subprocess

    import numpy as np

    script = __import__("pathlib").Path(__file__).resolve().parents[1] / "paraview" / "render.sh"
    for name, folder in radial_and_square_runs.items():
        out = tmp_path / f"{name}_png"
        proc = subprocess.run([str(script), str(folder), str(out)], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        for png in ("A.png", "A_line.png"):
            assert (out / png).stat().st_size > 5000
        with open(out / "A_line.csv") as f:
            rows = list(csv.DictReader(f))
        A = np.array([float(r["A"]) for r in rows])
        assert len(A) > 100 and not any(math.isnan(v) for v in A)  # real data, no NaN
        summary = json.loads((folder / "summary.json").read_text())
        assert abs(A.max() - summary["peak_A"]) < 0.01 * summary["peak_A"]
        assert ("V:0" in rows[0]) == (name == "square")  # V a 3-vector on the mesh, a scalar when radial
