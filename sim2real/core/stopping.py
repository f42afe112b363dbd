"""Stop requests: Ctrl-C (SIGINT), SIGTERM and SIGHUP stop a run the same way.

``kill``, ``timeout``, SLURM, systemd and ``docker stop`` send SIGTERM; a dropped SSH session sends SIGHUP. The
command-line programs turn each into :class:`StopRequested`, a :class:`KeyboardInterrupt`, so every layer that
handles Ctrl-C (the robot backend cancels its active goal, the runner keeps the finished episodes and prints the
resume command) handles them alike. The exit code is the shell's for a death by that signal: 128 + its number
(130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP), so schedulers and scripts see what they expect.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: the signals that stop a run cleanly (SIGKILL cannot be caught: a killed run resumes from its last checkpoint)
STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopRequested(KeyboardInterrupt):
    """A stop signal arrived (raised in the main thread by the programs' signal handler).

    Attributes:
        signum: the signal's number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def stop_reason(err: KeyboardInterrupt) -> tuple[str, int]:
    """What stopped the run, in words, and the exit code: ``("stopped by SIGTERM", 143)``.

    A plain KeyboardInterrupt (Python's own Ctrl-C handler) is SIGINT.
    """
    signum = err.signum if isinstance(err, StopRequested) else int(signal.SIGINT)
    if signum == signal.SIGINT:
        return "interrupted (Ctrl-C)", 128 + signum
    name = signal.Signals(signum).name
    why = " (the terminal or SSH session closed)" if signum == signal.SIGHUP else ""
    return f"stopped by {name}{why}", 128 + signum


def requested_stop(err: BaseException) -> StopRequested | None:
    """The stop request behind ``err``: ``err`` itself, or one that a library's clean-up replaced by another error
    (Python keeps it as the new error's ``__context__``); None when no stop signal is involved."""
    seen: set[int] = set()
    current: BaseException | None = err
    while current is not None and id(current) not in seen:
        if isinstance(current, StopRequested):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


class _Deferral:
    """Whether the main thread is in a block that holds stop signals back, and the signal that came meanwhile."""

    depth = 0
    pending: int | None = None


def hold_back_stop(signum: int) -> bool:
    """For the programs' signal handler: True (the stop is noted, raised later) inside
    :func:`stop_signals_deferred`, else False (raise it now)."""
    if _Deferral.depth == 0:
        return False
    _Deferral.pending = _Deferral.pending or int(signum)
    return True


@contextmanager
def stop_signals_deferred() -> Iterator[None]:
    """Hold the stop signals back for the block (short library work whose clean-up a stop raised inside would
    break, such as Hydra reading a config file); one that came meanwhile is raised as the block ends. Main thread
    only; elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _Deferral.depth += 1
    try:
        yield
    finally:
        _Deferral.depth -= 1
        if _Deferral.depth == 0 and _Deferral.pending is not None:
            signum, _Deferral.pending = _Deferral.pending, None
            raise StopRequested(signum)
