"""The documented examples run as printed, the way a user runs them: the README's tour through the console
scripts in a shell, the docs' Python examples in a fresh interpreter."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from support.cli import subprocess_env

ROOT = Path(__file__).resolve().parents[1]


def block(page: Path, heading: str, language: str) -> str:
    """The first fenced ``language`` block under ``heading`` in ``page``."""
    section = page.read_text().split(f"\n{heading}\n", 1)[1]
    return section.split(f"```{language}\n", 1)[1].split("\n```", 1)[0]


def run_python(code: str, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    script = cwd / "example.py"
    script.write_text(code)
    return subprocess.run(
        [sys.executable, str(script)], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=subprocess_env()
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.e2e
@pytest.mark.timeout(600)
def test_the_readme_tour_runs_as_printed(tmp_path):
    """Every line of the tour, in bash, with the console scripts of this interpreter's environment on PATH. The
    one change: the emulator's port 9090 becomes a free one, so that nothing else on the machine collides."""
    tour = block(ROOT / "README.md", "## A five-minute tour", "bash")
    lines = [line for line in tour.splitlines() if not line.startswith("source .venv/bin/activate")]
    script = "set -euo pipefail\n" + "\n".join(lines).replace("9090", str(free_port())) + "\n"
    env = {**subprocess_env(), "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=580
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    runs = sorted(p.parent for p in (tmp_path / "outputs").rglob("episodes.csv"))
    backends = {pd.read_csv(run / "episodes.csv")["backend"].iloc[0] for run in runs}
    assert len(runs) == 4 and backends == {"sim", "ros"}, runs
    assert (tmp_path / "outputs" / "plots" / "summary.md").is_file()


@pytest.mark.e2e
@pytest.mark.timeout(600)
def test_the_deep_pilco_python_example_runs(tmp_path):
    """About a minute on a quiet core; the bound leaves room for a machine shared with other work."""
    code = block(ROOT / "docs/guide/pilco.md", "## Python API on other environments", "python")
    done = run_python(code, tmp_path, timeout=580)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = [line for line in done.stdout.splitlines() if line.startswith("episode ")]
    assert len(lines) == 3, done.stdout


@pytest.mark.e2e
@pytest.mark.timeout(400)
def test_the_training_python_example_runs(tmp_path):
    code = block(ROOT / "docs/guide/training.md", "## From Python", "python")
    done = run_python(code, tmp_path, timeout=380)
    assert done.returncode == 0, done.stderr[-3000:]
    episodes = pd.read_csv(tmp_path / "outputs/runs/notebook/episodes.csv")
    assert list(episodes["phase"].value_counts().sort_index()) == [10, 50]  # test, train
