"""The programs' stop-signal handler: SIGINT, SIGTERM and SIGHUP raise :class:`StopRequested` in the main thread.

The first signal stops the run (the robot's goal is cancelled, finished episodes kept); a second one while the run
is stopping is only reported, so that cleaning up (cutting files back to the last checkpoint) is never cut short.
A signal that was ignored when the program started stays ignored (``nohup`` ignores SIGHUP, a background job in a
non-interactive shell SIGINT).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from sim2real.apps.guard import discard_hydra_leftovers
from sim2real.core.stopping import STOP_SIGNALS, StopRequested, hold_back_stop, requested_stop, stop_reason


class _Handler:
    def __init__(self, program: str) -> None:
        self.program = program
        self.stopping = False

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.stopping:
            name = signal.Signals(signum).name
            print(f"{self.program}: {name}: already stopping (cutting files back, closing the robot's connection)",
                  file=sys.stderr, flush=True)  # fmt: skip
            return
        self.stopping = True
        if not hold_back_stop(signum):  # inside stop_signals_deferred: raised as that block ends
            raise StopRequested(signum)


@contextmanager
def stop_signals(program: str) -> Iterator[None]:
    """Handle the stop signals for the block (main thread only; elsewhere nothing changes); restores the previous
    handlers afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handler = _Handler(program)
    previous = {}
    for signum in STOP_SIGNALS:
        current = signal.getsignal(signum)
        if current == signal.SIG_IGN:
            continue
        previous[signum] = current
        signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, signal.SIG_DFL if old is None else old)  # None: set outside Python


@contextmanager
def program_stops(program: str) -> Iterator[None]:
    """A program's whole work: the stop signals handled (:func:`stop_signals`), and a stop that reaches this far (in
    Hydra's own work, before or after the run, or hidden by a library's clean-up error) ends the program with
    128 + the signal's number, after removing the run dirs Hydra made for runs that recorded nothing."""
    with stop_signals(program):
        try:
            yield
        except KeyboardInterrupt as err:
            _exit_stopped(program, err)
        except Exception as err:
            if (stop := requested_stop(err)) is None:
                raise
            _exit_stopped(program, stop)


def _exit_stopped(program: str, err: KeyboardInterrupt) -> None:
    reason, code = stop_reason(err)
    discard_hydra_leftovers()
    print(f"{program}: {reason}", file=sys.stderr)
    sys.exit(code)
