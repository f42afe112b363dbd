"""Running ``sim2real-train`` in a subprocess from the tests, bounded in time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

TRAIN_CODE = "from sim2real.apps.train import main; main()\n"  #: what the ``sim2real-train`` entry point runs
TRAIN = [sys.executable, "-c", TRAIN_CODE]


def subprocess_env() -> dict[str, str]:
    """Environment for CLI subprocesses: no JIT compiles, unbuffered output."""
    return {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONUNBUFFERED": "1"}


def start_train(args: list[str], run_dir: Path, cwd: Path, *, prelude: str = "") -> subprocess.Popen:
    """``sim2real-train ARGS`` writing into ``run_dir``, started in the background; ``prelude``: Python code run in
    the process before it (a test's patch)."""
    return subprocess.Popen(
        [sys.executable, "-c", prelude + TRAIN_CODE, *args, f"hydra.run.dir={run_dir}"],
        cwd=cwd, env=subprocess_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def wait_for_rows(path: Path, lines: int, process: subprocess.Popen, timeout: float = 90) -> None:
    """Wait until ``path`` has at least ``lines`` lines (header included); fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.is_file() and path.read_text().count("\n") >= lines:
            return
        assert process.poll() is None, process.communicate()
        time.sleep(0.01)
    pytest.fail(f"{path} did not reach {lines} lines in {timeout} s")


def start_train_signalled(
    args: list[str], run_dir: Path, cwd: Path, *, after_step_rows: int, signum: signal.Signals
) -> subprocess.Popen:
    """``sim2real-train ARGS`` in the background, sending itself ``signum`` right after writing its
    ``after_step_rows``-th steps.csv row: a kill or a freeze at a chosen point, whatever the machine's speed."""
    prelude = (
        "import itertools, os\n"
        "from sim2real.experiment.runformat.tables import CsvTable\n"
        "write, step_rows = CsvTable.write, itertools.count(1)\n"
        "def write_then_signal(table, row):\n"
        "    write(table, row)\n"
        f"    if table.path.name == 'steps.csv' and next(step_rows) == {after_step_rows}:\n"
        f"        os.kill(os.getpid(), {int(signum)})\n"
        "CsvTable.write = write_then_signal\n"
    )
    return start_train(args, run_dir, cwd, prelude=prelude)


def killed_train(args: list[str], run_dir: Path, cwd: Path, *, after_step_rows: int) -> int:
    """``sim2real-train ARGS`` SIGKILLed right after its ``after_step_rows``-th steps.csv row (see
    :func:`start_train_signalled`), waited for. Returns the rows on disk (header excluded)."""
    process = start_train_signalled(args, run_dir, cwd, after_step_rows=after_step_rows, signum=signal.SIGKILL)
    _, err = process.communicate(timeout=240)
    assert process.returncode == -signal.SIGKILL, err[-3000:]  # killed there, not finished or failed
    return (run_dir / "steps.csv").read_text().count("\n") - 1


def wait_until_stopped(process: subprocess.Popen, timeout: float = 120) -> None:
    """Wait until ``process`` is stopped (SIGSTOP); fail if it ends first or after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        pid, status = os.waitpid(process.pid, os.WUNTRACED | os.WNOHANG)
        if pid and os.WIFSTOPPED(status):
            return
        assert not pid, f"the process ended (wait status {status}) before it stopped"
        time.sleep(0.01)
    pytest.fail(f"the process did not stop in {timeout} s")
