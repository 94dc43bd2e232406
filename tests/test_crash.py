"""Crash safety: killed runs resume to the uninterrupted answer and
keep their frames, SIGTERM checkpoints and says how to resume, one run per
folder, `resume` validates what it reads, and bad input is one line, exit 2,
before any work or output."""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from conftest import ROOT, child_env, run_cli, run_main
from dolfinx_halo.io.files import read_csv
from dolfinx_halo.io.series import STALL_ENV

pytestmark = pytest.mark.serial  # each test spawns its own runs

RUN = ["solve", "--geometry", "square", "--alpha", "0.1", "--cells", "12", "--T", "3",
       "--checkpoint-interval", "0.25", "--output-interval", "0.25"]
#: kill points in the default suite; HALO_KILLS=N runs N
KILLS = int(os.environ.get("HALO_KILLS", "3"))


def _env():
    return child_env()


def _start(args, ranks=2, env=None, mpirun=()):
    cmd = ["mpirun", *mpirun, "-n", str(ranks), sys.executable, "-m", "dolfinx_halo", *map(str, args)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(_env(), **(env or {})), cwd=ROOT)


def _descendants(pid):
    """Every process below ``pid`` (OpenMPI gives each rank its own process group)."""
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            found.append(c)
            todo.append(c)
    return found


def _kill_all(proc):
    """SIGKILL the run, every process by its id (ranks first, then mpirun)."""
    for pid in [*_descendants(proc.pid), proc.pid]:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.communicate(timeout=60)


def _wait_for_checkpoint(folder, proc, timeout=120):
    start = time.time()
    while time.time() - start < timeout:
        if os.path.isdir(folder) and any(n.endswith(".h5") for n in os.listdir(folder)):
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("no checkpoint appeared")


def _series_frames(folder):
    """The times each XDMF index of a run folder names, after checking that
    every index parses and every HDF5 dataset it names opens with h5py with the
    shape the index gives (a frame lost to a kill fails here)."""
    import xml.etree.ElementTree as ET

    times = {}
    for name in sorted(os.listdir(folder)):
        if not name.endswith(".xdmf"):
            continue
        root = ET.parse(os.path.join(folder, name)).getroot()  # raises on a torn index
        for item in root.iter("DataItem"):
            if item.get("Format") != "HDF":
                continue
            file, dataset = item.text.strip().split(":", 1)
            with h5py.File(os.path.join(folder, file), "r") as h5:
                shape = h5[dataset].shape
            assert list(shape) == [int(n) for n in item.get("Dimensions").split()], (name, item.text, shape)
        times[name] = sorted({float(t.get("Value")) for t in root.iter("Time")})
    return times


def _assert_frames_kept(folder, at_least):
    """Both indexes of the killed segment name a prefix of the schedule (0,
    0.25, ...) of at least ``at_least`` frames; they differ by at most the
    frame in flight (a kill between the two renames). Returns the
    dolfinx index's count."""
    times = _series_frames(folder)
    for name in ("fields.xdmf", "paraview.xdmf"):
        kept = times[name]
        assert len(kept) >= at_least and np.allclose(kept, 0.25 * np.arange(len(kept))), (name, kept)
    assert abs(len(times["fields.xdmf"]) - len(times["paraview.xdmf"])) <= 1, times
    return len(times["fields.xdmf"])


def _resume_to_reference(out, profile, ranks):
    resumed = run_cli("resume", out, ranks=ranks)
    assert resumed.returncode == 0, resumed.stderr
    final = read_csv(out / "profile.csv")
    for key in ("A", "e", "V"):
        assert np.allclose(final[key], profile[key], rtol=1e-6, atol=1e-7), key
    assert len(_series_frames(out)["fields_part2.xdmf"]) >= 1
    assert not os.path.exists(out / ".lock")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run (2 ranks): its profile, and the time from its first
    checkpoint to its end (the window the kills are drawn from)."""
    out = tmp_path_factory.mktemp("full") / "run"
    proc = _start([*RUN, "--out", out])
    _wait_for_checkpoint(out / "checkpoints", proc)
    start = time.time()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return read_csv(out / "profile.csv"), time.time() - start


@pytest.mark.slow
def test_killed_runs_resume_to_the_uninterrupted_answer(tmp_path, reference):
    """SIGKILL of every process of an `mpirun -n 2` run at random moments after
    its first checkpoint; `resume` alternately on 1 and 2 ranks reaches the
    uninterrupted run's final state, the killed segment's frames stay readable
    and the resumed ones are a new segment."""
    profile, wall = reference
    rng = random.Random(1)
    done = 0
    for k in range(KILLS):
        out = tmp_path / f"kill{k}"
        proc = _start([*RUN, "--out", out])
        _wait_for_checkpoint(out / "checkpoints", proc)
        time.sleep(rng.uniform(0.0, 0.9 * wall))
        if proc.poll() is not None:  # finished before the kill: nothing to resume
            proc.communicate()
            continue
        _kill_all(proc)
        ranks = 1 + k % 2
        resumed = run_cli("resume", out, ranks=ranks)
        if os.path.exists(out / "summary.json") and not os.path.exists(out / "fields_part2.xdmf"):
            # killed after its summary: the run had finished, and resume says so
            assert resumed.returncode == 2 and "is finished" in resumed.stderr, (k, resumed.stderr)
        else:
            done += 1
            assert resumed.returncode == 0, (k, resumed.stderr)
            assert "taking over the lock" in resumed.stdout, resumed.stdout
            assert len(_series_frames(out)["fields_part2.xdmf"]) >= 1
            assert not os.path.exists(out / ".lock")
        final = read_csv(out / "profile.csv")
        for key in ("A", "e", "V"):
            assert np.allclose(final[key], profile[key], rtol=1e-6, atol=1e-7), (k, key)
        _assert_frames_kept(out, 1)  # the killed segment's frames are readable
    print(f"{done} of {KILLS} kills resumed mid-run, every one to the uninterrupted state")
    assert done >= 1


#: a run long enough for a signal to land while it steps (750 steps)
LONG_RUN = [*RUN, "--dt", "0.004"]


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    """LONG_RUN's uninterrupted profile (2 ranks)."""
    out = tmp_path_factory.mktemp("long") / "run"
    proc = _start([*LONG_RUN, "--out", out])
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return read_csv(out / "profile.csv")


@pytest.mark.slow
@pytest.mark.parametrize("stage", ["write", "close", "index"])
def test_a_kill_inside_a_frames_write_loses_no_frame(tmp_path, reference, stage):
    """Every rank of an `mpirun -n 2` run stalls at frame K inside the frame's
    write (its file half written), before its close, or after its rename and
    before the indexes name it (fault injection, DOLFINX_HALO_FAULT_STALL);
    SIGKILL of every process there: both indexes parse, name frames 0..K-1,
    every dataset they name opens, and `resume` reaches the uninterrupted
    answer."""
    profile, _ = reference
    for k in (2, 7):  # frame 2 (T = 0.5) comes after the first checkpoint (0.25)
        out = tmp_path / f"{stage}{k}"
        proc = _start([*RUN, "--out", out], env={STALL_ENV: f"{stage}:{k}"})
        deadline = time.time() + 120
        while not all(os.path.exists(out / "fields" / f"stalled.{r}") for r in range(2)):
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.02)
        _kill_all(proc)
        assert _assert_frames_kept(out, 0) == k
        _resume_to_reference(out, profile, ranks=2)


@pytest.mark.slow
def test_kills_inside_a_frames_close_lose_no_frame(tmp_path, reference):
    """Every rank pauses 0.3 s before closing frame K's file, then closes it; the
    SIGKILL of every process is sent at the first change of that file after the
    pause (the close writing HDF5's metadata), KILLS times: no frame lost, and
    `resume` reaches the uninterrupted answer. Whether a kill lands inside the close or just
    after it is the machine's timing (measured 8 of 20 inside, and 1 of 12 on another day): up to
    4 KILLS tries until one has; with none the test is skipped, saying so (it did not see its case)."""
    profile, _ = reference
    inside = 0
    for n in range(4 * KILLS):
        if n >= KILLS and inside:
            break
        k = 2 + n % 8
        out = tmp_path / f"close{n}"
        proc = _start([*RUN, "--out", out], env={STALL_ENV: f"close:{k}:0.3"})
        frame = out / "fields" / f"frame_{k:06d}.tmp.h5"
        deadline = time.time() + 120
        while not all(os.path.exists(out / "fields" / f"stalled.{r}") for r in range(2)):
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.005)
        before = os.stat(frame)
        while True:
            try:
                now = os.stat(frame)
            except FileNotFoundError:  # closed and renamed between two looks
                break
            if (now.st_size, now.st_mtime_ns) != (before.st_size, before.st_mtime_ns):
                inside += 1
                break
        _kill_all(proc)
        assert _assert_frames_kept(out, k) in (k, k + 1)
        _resume_to_reference(out, profile, ranks=2)
    print(f"{inside} of {n + 1} kills inside the close (the others just after it): no frame lost")
    if not inside:
        pytest.skip(f"no kill of {n + 1} landed inside the close (each just after it, no frame lost): "
                    "this machine's close is quicker than the watch")


def _watch_and_kill(out, proc, rng):
    """SIGKILL the run at a random change of its field series' files (a file
    appears, or its size or modification time changes), drawn among the
    changes after its first checkpoint; returns the file that changed.
    A new file counts: a frame's file is written once under a tmp name and
    renamed, so on a fast machine the poll rarely sees one grow (CI ran all
    12 frames of a run between two polls' growth checks)."""
    seen, changes, target = {}, 0, rng.randint(1, 8)
    deadline = time.time() + 120
    while proc.poll() is None and time.time() < deadline:
        ready = os.path.isdir(out / "checkpoints") and os.listdir(out / "checkpoints")
        for root, dirs, files in os.walk(out):
            dirs[:] = [d for d in dirs if d != "checkpoints"]
            for name in files:
                if ".h5" not in name:
                    continue
                path = os.path.join(root, name)
                try:
                    st = os.stat(path)
                except FileNotFoundError:
                    continue
                key = (st.st_size, st.st_mtime_ns)
                if seen.get(path) != key and ready:
                    changes += 1
                    if changes >= target:
                        _kill_all(proc)
                        return path
                seen[path] = key
    proc.communicate()
    return None


@pytest.mark.slow
def test_kills_at_random_changes_of_the_series_files_lose_no_frame(tmp_path, reference):
    """SIGKILL of every process of an `mpirun -n 2` run at the moment one of
    its series' HDF5 files changes (polled; so inside a frame's write or close),
    KILLS times: no frame written before is lost, and `resume` reaches the
    uninterrupted answer."""
    profile, _ = reference
    rng = random.Random(7)
    killed = []
    for k in range(KILLS):
        out = tmp_path / f"kill{k}"
        proc = _start([*RUN, "--out", out])
        path = _watch_and_kill(out, proc, rng)
        if path is None:  # the run ended first
            continue
        killed.append(os.path.relpath(path, out))
        _assert_frames_kept(out, 1)
        _resume_to_reference(out, profile, ranks=1 + k % 2)
    print(f"killed at changes of {killed}: no frame lost, every run resumed to the uninterrupted state")
    assert len(killed) >= max(1, KILLS // 2)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_writes_a_checkpoint_and_says_how_to_resume(tmp_path, reference, signum):
    """SIGTERM or SIGINT (Ctrl-C) to a run: a checkpoint after the step in
    progress, one line naming it and the resume command, exit 128 + N; the
    resumed run ends where an
    uninterrupted one does. (Under mpirun the ranks do the same; mpirun itself
    then reports its own status.)"""
    profile, _ = reference
    out = tmp_path / f"signal{int(signum)}"
    cmd = [sys.executable, "-m", "dolfinx_halo", *RUN, "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=ROOT)
    _wait_for_checkpoint(out / "checkpoints", proc)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    assert "checkpoint" in err and f"resume {out}" in err and len(err.strip().splitlines()) == 1, err
    assert run_cli("resume", out, ranks=2).returncode == 0
    final = read_csv(out / "profile.csv")
    assert np.allclose(final["A"], profile["A"], rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("target, signum", [("mpirun", signal.SIGTERM), ("mpirun", signal.SIGINT),
                                            ("ranks", signal.SIGINT)])
@pytest.mark.slow
def test_a_signal_under_mpirun_checkpoints_and_resumes(tmp_path, long_reference, target, signum):
    """SIGTERM or SIGINT to `mpirun -n 2` (a job scheduler; Ctrl-C in a
    terminal), or SIGINT to both ranks: one line of ours naming the checkpoint
    and the resume command, the checkpoint exists, `resume` ends where an
    uninterrupted run does, and the exit status is not 0 (OpenMPI 4.1: mpirun
    signalled gives 1, the ranks signalled 128 + N). OpenMPI 5's mpirun kills
    the ranks at once: then only the exit status and the resume from the last
    scheduled checkpoint are asserted. The run is long enough
    that the signal lands while it steps: OpenMPI 4.1's mpirun, signalled,
    sends the ranks SIGCONT, SIGTERM 1 s later and SIGKILL 1 s after that."""
    profile = long_reference
    out = tmp_path / f"{target}{int(signum)}"
    # OpenMPI 4's default second between SIGTERM and SIGKILL was missed once on a loaded machine
    # (CI beside another suite): the test takes the README's remedy, 4 s
    wider = ("--mca", "odls_base_sigkill_timeout", "4") if target == "mpirun" and _openmpi_major() == 4 else ()
    # every rank pauses 6 s inside frame 2's write (after the first checkpoint): the signal lands
    # there whatever the load (OpenMPI 4 sends SIGTERM 4 s after it, SIGKILL 4 s later), and
    # the run cannot end before it (it did once on a loaded machine: no line)
    proc = _start([*LONG_RUN, "--out", out], mpirun=wider, env={STALL_ENV: "write:2:6"})
    deadline = time.time() + 120
    while not all(os.path.exists(out / "fields" / f"stalled.{r}") for r in range(2)):
        assert proc.poll() is None and time.time() < deadline, proc.communicate()
        time.sleep(0.02)
    for pid in ([proc.pid] if target == "mpirun" else _descendants(proc.pid)):
        if target == "mpirun" or _is_rank(pid):
            os.kill(pid, signum)
    _, err = proc.communicate(timeout=120)
    if target == "mpirun" and _openmpi_major() >= 5:
        # OpenMPI 5 (prterun) kills the ranks at once (measured on 5.0.7: no handler runs);
        # nothing is written on the way out, and the run resumes from its last scheduled checkpoint
        assert proc.returncode != 0, err
        print(f"{target} {signal.Signals(signum).name}: exit {proc.returncode} (OpenMPI 5: killed at once)")
        _resume_to_reference(out, profile, ranks=2)
        return
    ours = [line for line in err.splitlines() if line.startswith("python -m dolfinx_halo")]
    assert proc.returncode != 0 and len(ours) == 1, (proc.returncode, err)
    assert "stopped by SIG" in ours[0] and f"resume {out}" in ours[0], ours
    checkpoint = ours[0].split("checkpoint ", 1)[1].split(" written", 1)[0]
    assert os.path.isfile(checkpoint), ours
    if target == "ranks":
        assert proc.returncode == 128 + signum, proc.returncode
    print(f"{target} {signal.Signals(signum).name}: exit {proc.returncode}")
    _resume_to_reference(out, profile, ranks=2)


def _openmpi_major():
    out = subprocess.run(["mpirun", "--version"], capture_output=True, text=True, env=_env()).stdout
    words = out.split()
    return int(words[words.index("MPI)") + 1].split(".")[0]) if "MPI)" in words else 0


def _is_rank(pid):
    """A process of the run's Python ranks (``-m dolfinx_halo`` in its arguments; not mpirun, whose
    arguments hold it too, nor its helpers; the run's folder may hold any word)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            args = f.read().split(b"\0")
        launchers = (b"mpirun", b"mpiexec", b"orterun", b"prterun")
        return b"dolfinx_halo" in args and os.path.basename(args[0]) not in launchers
    except OSError:
        return False


def _one_line_exit_2(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.mark.slow
def test_one_run_per_folder(tmp_path):
    out = tmp_path / "run"
    small = ["solve", "--geometry", "sphere", "--cells", "20", "--checkpoint-interval", "0.25"]
    assert run_cli(*small, "--T", "1", "--out", out).returncode == 0
    line = _one_line_exit_2(run_cli(*small, "--T", "0.5", "--alpha", "0.2", "--out", out))
    assert "--overwrite" in line
    assert json.load(open(out / "case.json"))["params"]["alpha"] == 0.1  # the old run is intact
    assert run_cli(*small, "--T", "0.5", "--alpha", "0.2", "--overwrite", "--out", out).returncode == 0
    for name in os.listdir(out / "checkpoints"):  # none left of the old run (T = 1)
        with h5py.File(out / "checkpoints" / name, "r") as h5:
            assert h5.attrs["t"] <= 0.5 + 1e-9, name
    # a live writer's lock stops a second writer; a finished run's resume says it is finished
    with open(out / ".lock", "w") as f:
        f.write(f"{os.uname().nodename} {os.getpid()}\n")
    assert "being written" in _one_line_exit_2(run_cli("resume", out, "--T", "1"))
    os.remove(out / ".lock")
    assert "finished" in _one_line_exit_2(run_cli("resume", out))


@pytest.mark.slow
def test_resume_validates_what_it_reads(tmp_path):
    out = tmp_path / "run"
    assert run_cli("solve", "--geometry", "sphere", "--cells", "20", "--T", "1", "--checkpoint-interval", "0.25",
                   "--out", out).returncode == 0
    os.remove(out / "summary.json")  # as if killed
    case = json.load(open(out / "case.json"))
    # --T not beyond the newest checkpoint
    assert "not beyond" in _one_line_exit_2(run_cli("resume", out, "--T", "0.5"))
    # a truncated newest checkpoint: the previous one is used, with a line saying so
    newest = sorted(os.listdir(out / "checkpoints"))[-1]
    with open(out / "checkpoints" / newest, "r+b") as f:
        f.truncate(100)
    proc = run_cli("resume", out, "--T", "1.5")
    assert proc.returncode == 0 and "unreadable" in proc.stdout, proc.stdout + proc.stderr
    # case.json: a missing key, a wrong type, a checkpoint of another case
    for change, words in ((lambda c: c["params"].pop("Gamma"), "params.Gamma"),
                          (lambda c: c.update(cells="20"), "'cells'"),
                          (lambda c: c["params"].update(alpha=2.0), "mixes two runs")):
        bad = json.loads(json.dumps(case))
        change(bad)
        with open(out / "case.json", "w") as f:
            json.dump(bad, f)
        if os.path.exists(out / "summary.json"):
            os.remove(out / "summary.json")
        assert words in _one_line_exit_2(run_cli("resume", out, "--T", "2")), words


BAD = [
    ["--alpha", "nan"], ["--alpha", "inf"], ["--Gamma", "-1"], ["--Gamma", "1e300"], ["--V0", "0"],
    ["--V0", "inf"], ["--V0", "-2"], ["--M", "1e400"], ["--M", "nan"], ["--B", "-0.1"], ["--nu", "-1"],
    ["--e-b", "-1"], ["--eta", "0"], ["--eta-prime", "-3"], ["--dt", "inf"], ["--dt", "0"], ["--dt", "-1"],
    ["--cfl", "nan"], ["--cells", "0"], ["--cells", "1"], ["--cells", "x"], ["--cells", "1000000000"],
    ["--degree", "0"], ["--relaxation", "cubic"], ["--geometry", "torus"], ["--T", "inf"], ["--T", "0"],
    ["--T", "nan"], ["--output-interval", "0"], ["--checkpoint-interval", "-1"], ["--newton-tol", "2"],
    ["--tol", "nan"], ["--max-steps", "0"], ["--refine", "maybe"], ["--solver", "magic"],
]


@pytest.mark.parametrize("change", BAD, ids=[" ".join(c) for c in BAD])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(tmp_path, change):
    args = {"--geometry": "sphere", "--cells": "20", "--T": "1"}
    extra = []
    for key, value in zip(change[::2], change[1::2]):
        if key in args:
            args[key] = value
        else:
            extra += [key, value]
    out = tmp_path / "never"
    argv = ["solve", *[x for kv in args.items() for x in kv], *extra, "--out", out]
    status, _, err = run_main(*argv)  # refused before any run: in this process
    assert status == 2, (status, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert not os.path.exists(out)


@pytest.mark.slow
def test_bad_places_are_one_line_exit_2(tmp_path):
    afile = tmp_path / "file"
    afile.write_text("x")
    base = ["solve", "--geometry", "sphere", "--cells", "20", "--T", "1", "--out"]
    _one_line_exit_2(run_cli(*base, afile / "sub"))
    _one_line_exit_2(run_cli(*base, "/proc/no"))
    _one_line_exit_2(run_cli("resume", tmp_path / "missing"))
    # under mpirun: one line of ours (mpirun adds its own banner about the non-zero exit)
    proc = run_cli("solve", "--geometry", "sphere", "--cells", "2", "--T", "1", "--out", tmp_path / "r3", ranks=3)
    ours = [line for line in proc.stderr.splitlines() if line.startswith("python -m dolfinx_halo")]
    assert proc.returncode == 2 and len(ours) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "3 ranks" in ours[0] and not os.path.exists(tmp_path / "r3")


@pytest.mark.slow
def test_a_scene_refuses_a_given_folder_and_reuses_its_own(tmp_path):
    """A scene given --out that holds another run refuses it (exit 2, naming
    --overwrite); run again into its default results/NAME it clears that first."""
    out = tmp_path / "halo"
    assert run_cli("demo_halo", "--quick", "--out", out).returncode == 0
    assert "--overwrite" in _one_line_exit_2(run_cli("demo_halo", "--quick", "--out", out))
    assert run_cli("demo_halo", "--quick", "--out", out, "--overwrite").returncode == 0
    for _ in range(2):
        proc = run_cli("demo_halo", "--quick", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    assert os.path.isfile(tmp_path / "results" / "demo_halo" / "summary.json")
    assert not os.path.exists(tmp_path / "results" / "demo_halo" / ".lock")
