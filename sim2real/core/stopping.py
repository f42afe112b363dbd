"""Stop requests: Ctrl-C (SIGINT), SIGTERM and SIGHUP stop a run the same way.

``kill``, ``timeout``, SLURM, systemd and ``docker stop`` send SIGTERM; a dropped SSH session sends SIGHUP. The
command-line programs turn each into :class:`StopRequested`, a :class:`KeyboardInterrupt`, so every layer that
handles Ctrl-C (the robot backend cancels its active goal, the runner keeps the finished episodes and prints the
resume command) handles them alike. The exit code is the shell's for a death by that signal: 128 + its number
(130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP), so schedulers and scripts see what they expect.
"""

from __future__ import annotations

import signal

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
