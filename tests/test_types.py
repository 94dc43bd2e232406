"""The package's types: mypy over dolfinx_halo with the project's own configuration
(pyproject.toml's [tool.mypy]; `./setup.sh test` installs Debian's python3-mypy: 1.0.1 on Debian 12, 1.15.0 on 13)."""

import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.mark.one_process(reason="reads the source files")
def test_mypy_finds_no_error(tmp_path):
    pytest.importorskip("mypy", reason="mypy is not installed (./setup.sh test installs it)")
    done = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache")], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-1000:]
    assert "Success: no issues found" in done.stdout
