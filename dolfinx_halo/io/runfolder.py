"""One run per output folder.

A folder holds a run when it has any of RUN_FILES. `solve` (and a scene given
an explicit ``--out``) refuses such a folder unless told ``--overwrite``,
which clears it completely first; a scene's default folder (results/NAME) is
its own and is cleared before the scene runs again. While a run writes, the
folder holds LOCK (host and process id of rank 0): a second writer is
refused; the lock of a process that no longer exists (a killed run) is taken
over by `resume`, with a line saying so.
"""

import os
import shutil
import socket

#: the files (and folder) whose presence means the folder holds a run
RUN_FILES = ("case.json", "summary.json", "checkpoints", "fields.xdmf", "paraview.xdmf", "table.json", "phase.csv", "bench.csv")
LOCK = ".lock"


class FolderError(ValueError):
    """The folder cannot be used for this run (a usage error: exit 2)."""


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
