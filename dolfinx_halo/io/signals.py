"""Stopping on SIGINT / SIGTERM without losing the run.

While a run that checkpoints is stepping (:class:`dolfinx_halo.io.checkpoint.
CheckpointWriter` calls :func:`arm`; the driver disarms when the run ends,
however it ends), the first signal
is only noted; after the step in progress every rank agrees on it (one
allreduce a step), a checkpoint is written and :class:`Stopped` is raised, so
`resume` goes on from exactly there. Outside such a run, or at a second
signal, :class:`Stopped` is raised at once.
"""

import signal

#: the signal noted and not yet acted on (0: none)
pending = 0
_armed = False


class Stopped(BaseException):
    """The run was stopped by a signal (SIGINT, SIGTERM); ``checkpoint`` is
    the checkpoint written on the way out, if any. A BaseException, as
    KeyboardInterrupt is: a handler of solver failures (``except Exception``)
    must not take a Ctrl-C for one (the eigenvalue solve's did: the run went on
    and exited 0 with its stability "failed: SIGINT")."""

    def __init__(self, signum, checkpoint=None):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.checkpoint = signum, checkpoint


def _handler(signum, frame):
    global pending
    if _armed and not pending:
        pending = signum
        return
    raise Stopped(signum)


def install() -> None:
    """Handle SIGINT and SIGTERM as above (the command line does this)."""
    global pending
    pending = 0
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _handler)


def arm() -> None:
    """A checkpointing run is stepping: the first signal waits for the end of the step."""
    global _armed
    _armed = True


def disarm() -> None:
    """No checkpointing run is stepping: a signal stops at once."""
    global _armed
    _armed = False
