"""The README's Python example of Deep PILCO runs as printed (copied into a fresh interpreter)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from support.cli import subprocess_env

README = Path(__file__).resolve().parents[1] / "README.md"
HEADING = "### Python API on other environments"


def _example() -> str:
    """The first ```python block under the README heading of the Deep PILCO API."""
    section = README.read_text().split(f"\n{HEADING}\n", 1)[1]
    return section.split("```python\n", 1)[1].split("\n```", 1)[0]


@pytest.mark.e2e
def test_the_readme_python_example_runs(tmp_path):
    script = tmp_path / "example.py"
    script.write_text(_example())
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=subprocess_env()
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.startswith("episode ")]
    assert len(lines) == 3, proc.stdout
