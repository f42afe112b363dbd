"""Shared test set-up: no numba compiles, and fixtures running sim2real-train in-process or in a subprocess."""

import logging
import os
import signal
import subprocess
import sys
import tempfile

import pytest

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # before anything imports numba (tianshou)
# the simulator's compiled kernels cache their machine code in a temporary dir, not beside the package's sources
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(tempfile.gettempdir(), "sim2real-numba"))

# hypothesis keeps its example database and caches in ./.hypothesis by default: tests write only to temporary dirs
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", os.path.join(tempfile.gettempdir(), "sim2real-hypothesis"))
# the per-user cache (Deep PILCO's torch.compile cache by default) goes to a temporary dir, never the real ~/.cache
os.environ["XDG_CACHE_HOME"] = os.path.join(tempfile.gettempdir(), "sim2real-test-cache")

from hypothesis import HealthCheck, settings
from support.cli import TRAIN, subprocess_env

# Property tests draw the same examples on every run (derandomised: a seed per test, no example database), so the
# suite cannot fail by chance, in CI or in `make test`. `SIM2REAL_HYPOTHESIS=explore` draws new examples each run
# (more of them): for looking for new counterexamples, which then become explicit @example cases.
_PROPERTY_PROFILE = {"database": None, "deadline": None, "suppress_health_check": [HealthCheck.function_scoped_fixture]}
settings.register_profile("fixed", derandomize=True, print_blob=True, **_PROPERTY_PROFILE)
settings.register_profile("explore", derandomize=False, print_blob=True, **_PROPERTY_PROFILE)
settings.load_profile(os.environ.get("SIM2REAL_HYPOTHESIS", "fixed"))

# A suite started in the background by a non-interactive shell inherits SIGINT as ignored, and an ignored signal
# stays ignored in every subprocess: the Ctrl-C tests need Python's own handling, here and in the CLIs they start.
signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _root_logging_restored():
    """Each test leaves the root logger as it found it: a CLI called in-process (Hydra's job logging, the resume
    path's ``basicConfig``) installs handlers on the test's captured stdout, which pytest closes after the test; a
    later record from another thread (the rosbridge client's reactor) would hit that closed stream."""
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    yield
    for handler in root.handlers:
        if handler not in handlers:
            handler.close()
    root.handlers[:] = handlers
    root.setLevel(level)


@pytest.fixture
def run_train(tmp_path):
    """Run ``sim2real-train ARGS`` in a subprocess in ``tmp_path`` (bounded by ``timeout`` s)."""

    def run(args: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
        return subprocess.run(
            [*TRAIN, *args], cwd=tmp_path, env=subprocess_env(), capture_output=True, text=True, timeout=timeout
        )

    return run


def _in_process(monkeypatch, tmp_path, program: str, main):
    """``run(args) -> exit code`` calling a console script's ``main`` in this process, cwd ``tmp_path``."""
    monkeypatch.chdir(tmp_path)

    def run(args: list[str]) -> int:
        monkeypatch.setattr(sys, "argv", [program, *args])
        try:
            main()
        except SystemExit as exit_:
            return exit_.code if isinstance(exit_.code, int) else 1
        return 0

    return run


@pytest.fixture
def train_cli(monkeypatch, tmp_path):
    """Call ``sim2real-train ARGS`` in this process (cwd ``tmp_path``); returns the exit code (0 when it returns)."""
    from sim2real.apps.train import main

    return _in_process(monkeypatch, tmp_path, "sim2real-train", main)


@pytest.fixture
def eval_cli(monkeypatch, tmp_path):
    """Call ``sim2real-eval ARGS`` in this process (cwd ``tmp_path``); returns the exit code (0 when it returns)."""
    from sim2real.apps.eval import main

    return _in_process(monkeypatch, tmp_path, "sim2real-eval", main)


#: fixtures that run a whole sim2real-train or -eval (in this process or in a subprocess): their tests are end to end
_END_TO_END_FIXTURES = {"run_train", "train_cli", "eval_cli"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that runs the CLI end to end ``e2e`` (``pytest -m "not e2e"``: the quick inner loop)."""
    for item in items:
        if _END_TO_END_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.e2e)
