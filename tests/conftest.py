"""Shared test set-up: no numba compiles, and helpers running sim2real-train in-process or in a subprocess."""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # before anything imports numba (tianshou)
# hypothesis keeps its example database and caches in ./.hypothesis by default: tests write only to temporary dirs
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", os.path.join(tempfile.gettempdir(), "sim2real-hypothesis"))

TRAIN = [sys.executable, "-c", "from sim2real.apps.train import main; main()"]


def subprocess_env() -> dict[str, str]:
    """Environment for CLI subprocesses: no JIT compiles, unbuffered output."""
    return {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONUNBUFFERED": "1"}


@pytest.fixture
def run_train(tmp_path):
    """Run ``sim2real-train ARGS`` in a subprocess in ``tmp_path`` (bounded by ``timeout`` s)."""

    def run(args: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
        return subprocess.run(
            [*TRAIN, *args], cwd=tmp_path, env=subprocess_env(), capture_output=True, text=True, timeout=timeout
        )

    return run


@pytest.fixture
def train_cli(monkeypatch, tmp_path):
    """Call ``sim2real-train ARGS`` in this process (cwd ``tmp_path``); returns the exit code (0 when it returns)."""
    from sim2real.apps.train import main

    monkeypatch.chdir(tmp_path)

    def run(args: list[str]) -> int:
        monkeypatch.setattr(sys, "argv", ["sim2real-train", *args])
        try:
            main()
        except SystemExit as exit_:
            return exit_.code if isinstance(exit_.code, int) else 1
        return 0

    return run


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
