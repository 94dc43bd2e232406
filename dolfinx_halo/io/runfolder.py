"""One run per output folder, and the folder a run writes into.

:class:`RunFolder` is made once at the top of a run (or a resume) and handed down:
it makes the folder, writes case.json when the case changes, gives the field series
and checkpoint writers, drops a coarser level's checkpoints and writes the closing
profile.csv and summary.json. A RunFolder of None writes nothing (a study's runs).

A folder holds a run when it has any of RUN_FILES. `solve` (and a scene given
an explicit ``--out``) refuses such a folder unless told ``--overwrite``,
which clears it completely first; a scene's default folder (results/NAME) is
its own and is cleared before the scene runs again. While a run writes, the
folder holds LOCK (host and process id of rank 0): a second writer is
refused; the lock of a process that no longer exists (a killed run) is taken
over by `resume`, with a line saying so.
"""

import json
import os
import shutil
import socket
from typing import Any

from .checkpoint import CheckpointWriter, latest_checkpoint
from .files import write_csv, write_json
from .series import FieldSeries, OutputSchedule, series_segment

#: the files (and folder) whose presence means the folder holds a run
RUN_FILES = ("case.json", "summary.json", "checkpoints", "fields.xdmf", "paraview.xdmf", "table.json", "phase.csv", "bench.csv")
LOCK = ".lock"


class FolderError(ValueError):
    """The folder cannot be used for this run (a usage error: exit 2)."""


def scene_folder(name: str) -> str:
    """A scene's own folder (its default): results/NAME."""
    return os.path.join("results", name)


class RunFolder:
    """The folder one run writes (``path`` None: none; every method is then a no-op)."""

    def __init__(self, path: str | None, comm) -> None:
        self.path, self.comm = path, comm
        self._case: dict | None = None  # case.json as last written
        if path is not None and comm.rank == 0:
            os.makedirs(path, exist_ok=True)

    @classmethod
    def of(cls, out: "str | RunFolder | None", comm) -> "RunFolder":
        """``out`` as a RunFolder (a path is made one)."""
        return out if isinstance(out, RunFolder) else cls(out, comm)

    def join(self, *names: str) -> str:
        assert self.path is not None, "a run without a folder has no files"
        return os.path.join(self.path, *names)

    def write_case(self, case: dict) -> None:
        """case.json (what resume goes on from), when it differs from the one written."""
        if self.path is not None and case != self._case:
            write_json(self.join("case.json"), case, self.comm)
            self._case = dict(case)

    def drop_checkpoints(self) -> None:
        """Remove checkpoints/ (a coarser level's are not the run's)."""
        if self.path is not None and self.comm.rank == 0:
            shutil.rmtree(self.join("checkpoints"), ignore_errors=True)

    def writers(self, model, interval: float | None, t0: float, first: bool, initial: bool,
                checkpoint_interval: float | None) -> list:
        """The field series (a frame every ``interval``, None: the answer only; ``first``: a new
        series) and the checkpoint writer of a run from t0; none without a folder."""
        if self.path is None:
            return []
        return [FieldSeries(model, series_segment(self.path, model.comm, first=first), OutputSchedule(interval, t0),
                            t0, initial=initial),
                CheckpointWriter(self.join("checkpoints"), checkpoint_interval, t0)]

    def finish(self, profile: dict, summary: dict) -> None:
        """profile.csv and summary.json of the finished run."""
        if self.path is not None:
            write_csv(self.join("profile.csv"), profile, self.comm)
            write_json(self.join("summary.json"), summary, self.comm)

    def finished(self) -> tuple[str, float] | None:
        """(status, t_end) of a run here that finished (summary.json says completed or steady)."""
        facts = None
        if self.path is not None and self.comm.rank == 0:
            try:
                with open(self.join("summary.json")) as f:
                    s = json.load(f)
                if s.get("status") in ("completed", "steady"):
                    facts = (s["status"], float(s.get("t_end") or 0.0))
            except (OSError, ValueError, KeyError):
                facts = None
        return self.comm.bcast(facts, root=0)

    def latest_checkpoint(self, log: Any) -> str | None:
        """The newest readable checkpoint (rank 0 reads, every rank gets it; what was skipped, logged)."""
        warnings: list[str] = []
        path = latest_checkpoint(self.join("checkpoints"), warnings.append) if self.comm.rank == 0 else None
        for line in warnings:
            log(f"resume: {line}")
        return self.comm.bcast(path, root=0)


def holds_run(folder) -> bool:
    return any(os.path.exists(os.path.join(folder, name)) for name in RUN_FILES)


def claim(folder, comm, overwrite=False, resume=False, log=print) -> None:
    """Make ``folder`` this run's (collective): refuse one that holds another
    run (unless ``overwrite``: clear it; or ``resume``: it is the run to
    continue), refuse one another live process is writing to, and lock it."""
    error = None
    if comm.rank == 0:
        try:
            error = _claim(folder, overwrite, resume, log)
        except OSError as err:
            error = f"cannot use {folder}: {err.strerror or err}"
    error = comm.bcast(error, root=0)
    if error:
        raise FolderError(error)


def _claim(folder, overwrite, resume, log):
    if resume:
        if not os.path.isfile(os.path.join(folder, "case.json")):
            return f"{folder} holds no run to resume (no case.json)"
    elif holds_run(folder):
        if not overwrite:
            return (f"{folder} holds another run ({', '.join(n for n in RUN_FILES if os.path.exists(os.path.join(folder, n)))}): "
                    f"choose another folder, or give --overwrite to clear it first")
        owner = _owner(folder)
        if owner is not None:
            return f"{folder} is being written by another run ({owner}); not cleared"
        shutil.rmtree(folder)
    os.makedirs(folder, exist_ok=True)
    if not os.access(folder, os.W_OK):
        return f"cannot use {folder}: not writable"
    owner = _owner(folder)
    if owner is not None:
        return f"{folder} is being written by another run ({owner})"
    lock = os.path.join(folder, LOCK)
    if os.path.exists(lock):
        log(f"{folder}: taking over the lock of a run that no longer exists ({_read(lock)})")
        os.remove(lock)
    fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    with os.fdopen(fd, "w") as f:
        f.write(f"{socket.gethostname()} {os.getpid()}\n")
    _remove_stale(folder, log)
    return None


def _remove_stale(folder, log):
    """Remove the temporary files (``*.tmp``: a checkpoint or a summary being written) a stopped
    run left in the folder and its checkpoints/ (the field series removes its own when it resumes)."""
    for where in (folder, os.path.join(folder, "checkpoints")):
        names = sorted(n for n in os.listdir(where) if n.endswith(".tmp")) if os.path.isdir(where) else []
        for name in names:
            os.remove(os.path.join(where, name))
        if names:
            log(f"{where}: removed {len(names)} temporary file(s) a stopped run left ({', '.join(names)})")


def release(folder, comm) -> None:
    """Remove this process's lock from ``folder`` (rank 0; no-op if not ours)."""
    if comm.rank == 0:
        lock = os.path.join(folder, LOCK)
        if _read(lock) == f"{socket.gethostname()} {os.getpid()}":
            os.remove(lock)


def _read(lock):
    try:
        with open(lock) as f:
            return f.read().strip()
    except OSError:
        return None


def _owner(folder):
    """'host pid' of a live process holding the folder's lock, else None (a
    lock from another host is taken as live: it cannot be checked from here)."""
    text = _read(os.path.join(folder, LOCK))
    if not text:
        return None
    host, _, pid = text.partition(" ")
    if host != socket.gethostname():
        return f"host {host}, pid {pid}"
    try:
        os.kill(int(pid), 0)
    except (ProcessLookupError, ValueError):
        return None
    except PermissionError:
        pass
    try:  # a killed process not yet reaped (a zombie) is not a writer
        with open(f"/proc/{int(pid)}/stat") as f:
            if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                return None
    except (OSError, IndexError):
        pass
    return f"pid {pid}"
