"""The wheel carries the Hydra configs, so sim2real-train works from a plain (non-editable) install."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_contains_every_config(tmp_path):
    source = tmp_path / "src"  # build from a copy: setuptools writes build/ and *.egg-info next to the sources
    ignore = shutil.ignore_patterns(".venv", ".git", "outputs", "build", "dist", "*.egg-info", "__pycache__", ".*cache")
    shutil.copytree(ROOT, source, ignore=ignore)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), str(source)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = tmp_path.glob("sim2real-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {f"sim2real/conf/{p.relative_to(ROOT / 'conf').as_posix()}" for p in (ROOT / "conf").rglob("*.yaml")}
    expected = {"config.yaml", "algo/dqn.yaml", "algo/random.yaml", "hydra/launcher/slurm.yaml"}
    assert {f"sim2real/conf/{name}" for name in expected} <= shipped
    assert shipped <= names
    assert {
        "sim2real/apps/train.py",
        "sim2real/experiment/runner/run.py",
        "sim2real/experiment/config/schema.py",
    } <= names
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    assert "sim2real-train = sim2real.apps.train:main" in zipfile.ZipFile(wheel).read(entry_points).decode()
