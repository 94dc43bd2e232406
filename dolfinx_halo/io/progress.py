"""What a run says while it runs (rank 0 only): :class:`Progress`, an observer
that, once a run has lasted QUIET_FOR seconds, writes a line on stderr with the
step, T (of T_end), dT, the mean rates or the Newton residual and, for a run to
a given T, an ETA; rewritten in place every TTY_EVERY seconds on a terminal, a
new line every LOG_EVERY seconds otherwise (a log file). Verbosity 0 (``-q``)
says nothing, 2 (``-v``) prints a line after every step.

The CLI sets the verbosity once (:func:`configure`); every run of a Case then
adds a Progress (dolfinx_halo.simulation). The answer in words: dolfinx_halo.report.
"""

import contextlib
import sys
import time
from typing import Any, Iterator

#: seconds before the first progress line (a quick run prints none), and between lines
QUIET_FOR, TTY_EVERY, LOG_EVERY = 1.0, 0.5, 5.0

_settings: dict[str, Any] = {"verbosity": 0, "stream": sys.stderr}  # off unless the CLI turns it on


def configure(verbosity, stream=None) -> None:
    """0: silent, 1: progress lines, 2: a line every step."""
    _settings["verbosity"] = int(verbosity)
    if stream is not None:
        _settings["stream"] = stream


def verbosity() -> int:
    return _settings["verbosity"]


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """No progress lines within (a study's many short runs on every rank)."""
    said = verbosity()
    configure(0)
    try:
        yield
    finally:
        configure(said)


class Progress:
    """Observer: progress lines of one run (see the module docstring)."""

    def __init__(self, comm, label, T=None):
        self.rank0 = comm.rank == 0
        self.label, self.T = label, T
        self.stream = _settings["stream"]
        self.level = _settings["verbosity"]
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start_wall = self.last = None
        self.t0 = 0.0
        self.open_line = False

    def start(self, model, state) -> None:
        self.start_wall = self.last = time.perf_counter()
        self.t0 = state.t

    def __call__(self, model, state):
        if not self.rank0 or self.level <= 0 or self.start_wall is None:
            return
        now = time.perf_counter()
        if state.final:
            if self.open_line:
                self.stream.write("\n")
                self.stream.flush()
                self.open_line = False
            return
        if self.level < 2:
            if now - self.start_wall < QUIET_FOR or now - self.last < (TTY_EVERY if self.tty else LOG_EVERY):
                return
        self.last = now
        line = self.line(state, now)
        if self.tty and self.level < 2:
            self.stream.write("\r" + line.ljust(100)[:150])
            self.open_line = True
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def line(self, state, now) -> str:
        """One progress line for ``state`` at wall time ``now``."""
        parts = [f"{self.label}: step {state.step}"]
        if state.residual is not None:
            parts.append(f"residual {state.residual:.2e}")
        else:
            parts.append(f"T = {state.t:.4g}" + (f" of {self.T:g}" if self.T else ""))
            parts.append(f"dT = {state.dt:.3g}")
            if state.rates is not None:
                parts.append(f"rates {state.rates[0]:.2e} {state.rates[1]:.2e}")
            done = state.t - self.t0
            if self.T and done > 0:
                eta = (now - self.start_wall) * (self.T - state.t) / done
                parts.append(f"ETA {eta:.0f} s to T = {self.T:g}")
        parts.append(f"{now - self.start_wall:.0f} s")
        return "  ".join(parts)
