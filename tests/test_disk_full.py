"""A disk that fills during a run: one line (which file, what is kept, the resume command), exit 4,
and a resume on a disk with room again removes what the stopped run left and finishes."""

import glob
import os
import subprocess

import pytest

from conftest import run_cli

RUN = ["solve", "--geometry", "disk", "--cells", "16", "--T", "20", "--output-interval", "0.05",
       "--checkpoint-interval", "0.5"]


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MB filesystem (tmpfs; root may mount one), remounted larger by ``grow``."""
    where = tmp_path / "small"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(where)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small filesystem here ({done.stderr.strip() or done.returncode})")

    def grow():
        subprocess.run(["mount", "-o", "remount,size=64m", str(where)], check=True)
    yield where, grow
    subprocess.run(["umount", str(where)], capture_output=True)


@pytest.mark.serial
@pytest.mark.slow
def test_a_full_disk_is_one_line_and_exit_4_and_resume_finishes(small_disk):
    where, grow = small_disk
    out = where / "run"
    proc = run_cli(*RUN, "--out", out)
    assert proc.returncode == 4, (proc.returncode, proc.stderr[-2000:])
    last = proc.stderr.strip().splitlines()[-1]
    assert "the disk is full" in last and "could not be written" in last, proc.stderr[-2000:]
    assert f"resume {out}" in last and "newest: ckpt_" in last, last
    assert "Traceback" not in proc.stderr
    left = glob.glob(str(out / "checkpoints" / "*.tmp")) + glob.glob(str(out / "*.tmp"))
    grow()
    proc = run_cli("resume", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not glob.glob(str(out / "checkpoints" / "*.tmp")) and not glob.glob(str(out / "*.tmp"))
    if left:  # (the write that failed may have been a frame's, which the series removes itself)
        assert "temporary file(s) a stopped run left" in proc.stdout + proc.stderr
    assert os.path.exists(out / "summary.json")
