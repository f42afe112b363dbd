"""Golden runs: steps.csv and episodes.csv of short fixed-seed runs, recorded once from the code before the
simulator's step was vectorised, so that the test can show the faster code writes the same rows.

Recording (only to add a configuration; the committed files must come from the old code)::

    cd tests && NUMBA_DISABLE_JIT=1 ../.venv/bin/python -m support.golden_runs

Kept: every steps.csv column and the episodes.csv columns that do not measure this machine's speed (the
measured ``compute_s`` and the cumulative ``wall_s`` are left out; columns added later are ignored).
"""

from __future__ import annotations

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

GOLDEN_DIR = Path(__file__).resolve().parent.parent / "data" / "golden_runs"

#: measured on this machine: not part of a run's rows
TIMED_COLUMNS = ("compute_s", "wall_s")

#: name -> sim2real-train overrides; every run 8 training and 2 test episodes of 10 iterations
CONFIGS: dict[str, list[str]] = {
    "random_1v1_sim": ["algo=random", "case=1v1", "backend=sim", "seed=3"],
    "random_1v2_sim": ["algo=random", "case=1v2", "backend=sim", "seed=4"],
    "random_1v1_twin_none": ["algo=random", "case=1v1", "backend=twin", "gap=none", "seed=5"],
    "random_1v2_twin_none": ["algo=random", "case=1v2", "backend=twin", "gap=none", "seed=6"],
    "random_1v1_twin_mild": ["algo=random", "case=1v1", "backend=twin", "gap=mild", "backend.gap.seed=1", "seed=7"],
    "random_1v2_twin_mild": ["algo=random", "case=1v2", "backend=twin", "gap=mild", "backend.gap.seed=2", "seed=8"],
    "random_1v1_twin_strong": [
        "algo=random", "case=1v1", "backend=twin", "gap=strong", "backend.gap.seed=3", "seed=9",
    ],
    "random_1v2_twin_strong": [
        "algo=random", "case=1v2", "backend=twin", "gap=strong", "backend.gap.seed=4", "seed=10",
    ],
    "dqn_1v2_sim": ["algo=dqn", "case=1v2", "backend=sim", "seed=11"],
    "dqn_1v2_twin_strong": ["algo=dqn", "case=1v2", "backend=twin", "gap=strong", "backend.gap.seed=5", "seed=12"],
}  # fmt: skip

COMMON = ["train.episodes=8", "eval.episodes=2", "output.progress=false"]


def read_rows(path: Path) -> list[dict[str, str]]:
    """A CSV file's rows as text, without the timed columns."""
    with path.open(newline="", encoding="utf-8") as handle:
        return [{k: v for k, v in row.items() if k not in TIMED_COLUMNS} for row in csv.DictReader(handle)]


def write_rows(path: Path, rows: list[dict[str, str]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def record(names: list[str]) -> None:
    """Run each configuration through the CLI and store its rows under :data:`GOLDEN_DIR`."""
    from support.cli import TRAIN, subprocess_env

    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = Path(tmp) / "run"
            command = [*TRAIN, *CONFIGS[name], *COMMON, f"hydra.run.dir={run_dir}"]
            subprocess.run(command, env=subprocess_env(), check=True, capture_output=True, timeout=600)
            for table in ("steps", "episodes"):
                write_rows(GOLDEN_DIR / f"{name}.{table}.csv", read_rows(run_dir / f"{table}.csv"))
        print("recorded", name, flush=True)


if __name__ == "__main__":
    record(sys.argv[1:] or list(CONFIGS))
