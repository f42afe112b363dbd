"""Running ``sim2real-train`` in a subprocess from the tests, bounded in time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

TRAIN = [sys.executable, "-c", "from sim2real.apps.train import main; main()"]


def subprocess_env() -> dict[str, str]:
    """Environment for CLI subprocesses: no JIT compiles, unbuffered output."""
    return {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONUNBUFFERED": "1"}


def start_train(args: list[str], run_dir: Path, cwd: Path) -> subprocess.Popen:
    """``sim2real-train ARGS`` writing into ``run_dir``, started in the background."""
    return subprocess.Popen(
        [*TRAIN, *args, f"hydra.run.dir={run_dir}"],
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


def kill_mid_episode(path: Path, process: subprocess.Popen, *, lines: int, episode_steps: int = 10) -> int:
    """SIGKILL ``process`` once ``path`` (a steps CSV) has at least ``lines`` lines and ends inside an episode.

    The process is frozen (SIGSTOP) before its file is counted, so the count is what the kill leaves on disk; a count
    that falls on an episode's end lets it run on to the next row. Returns the rows on disk (header excluded).
    """
    wait_for_rows(path, lines, process)
    while True:
        process.send_signal(signal.SIGSTOP)
        rows = path.read_text().count("\n") - 1
        if rows % episode_steps != 0:
            process.send_signal(signal.SIGKILL)
            process.communicate(timeout=30)
            return rows
        process.send_signal(signal.SIGCONT)
        wait_for_rows(path, rows + 2, process)
