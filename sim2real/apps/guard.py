"""Hydra callbacks of ``sim2real-train`` (``hydra.callbacks.run_dir_guard`` in ``conf/config.yaml``).

Hydra writes ``.hydra/config.yaml`` into the run dir before the task starts, so a run dir that already holds a
run (or is in use by another process) must be refused before that: :class:`RunDirGuard` does it when the run or
sweep starts. It also reports, at the end of a ``-m`` sweep, the jobs that were refused (each writes a note into
``<sweep dir>/.refused_jobs/``, whichever process or machine ran it) and exits 2 if there were any, after the
valid jobs have run.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from sim2real.experiment.runformat.layout import RECORD_FILES
from sim2real.experiment.runner.rundir import RunDirInUse, hold_run_dir, recorded_run

REFUSED_JOBS = ".refused_jobs"
REFUSED_EXIT = 2


def record_refused_job(sweep_dir: Path, job_num: int, message: str) -> None:
    """Note that job ``job_num`` of the sweep in ``sweep_dir`` was refused (read by :class:`RunDirGuard`)."""
    folder = sweep_dir / REFUSED_JOBS
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{job_num:06d}.txt").write_text(message + "\n", encoding="utf-8")


def _refuse(message: str) -> None:
    print(f"sim2real-train: {message}", file=sys.stderr)
    sys.exit(REFUSED_EXIT)


def _in_use(run_dir: Path) -> str:
    """The holder's description when another process holds ``run_dir`` ("" otherwise)."""
    if not run_dir.is_dir():
        return ""
    try:
        with hold_run_dir(run_dir):
            return ""
    except RunDirInUse as err:
        return str(err)


class RunDirGuard(Callback):
    """Refuses a run dir or sweep dir that holds runs before Hydra writes into it; reports refused sweep jobs."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        if OmegaConf.select(config, "resume") is not None:
            return  # refused by the task with its own message, before anything is written
        run_dir = Path(str(OmegaConf.select(config, "hydra.run.dir")))
        if busy := _in_use(run_dir):
            _refuse(busy)
        if held := recorded_run(run_dir):
            _refuse(
                f"{run_dir} already holds a run ({held}); continue it with resume={run_dir}, or choose another "
                "hydra.run.dir. Nothing was changed"
            )

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(OmegaConf.select(config, "hydra.sweep.dir")))
        held = sorted({p for name in RECORD_FILES for p in sweep_dir.glob(f"*/{name}")}) if sweep_dir.is_dir() else []
        if held:
            _refuse(
                f"hydra.sweep.dir = {sweep_dir} already holds runs ({held[0]}{', ...' if len(held) > 1 else ''}): "
                "a new sweep would reuse their job dirs. Choose another hydra.sweep.dir, or continue a stopped job "
                "with resume=<job dir>. Nothing was changed"
            )
        shutil.rmtree(sweep_dir / REFUSED_JOBS, ignore_errors=True)  # notes of an earlier, interrupted sweep

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        folder = Path(str(OmegaConf.select(config, "hydra.sweep.dir"))) / REFUSED_JOBS
        notes = [p.read_text(encoding="utf-8").strip() for p in sorted(folder.glob("*.txt"))]
        shutil.rmtree(folder, ignore_errors=True)
        if notes:
            lines = "\n  ".join(notes)
            _refuse(f"{len(notes)} job(s) of the sweep were refused (the other jobs ran):\n  {lines}")
