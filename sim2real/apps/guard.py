"""Hydra callbacks of ``sim2real-train`` and ``sim2real-eval`` (``hydra.callbacks.run_dir_guard`` in ``conf/``).

Hydra writes ``.hydra/config.yaml`` into the run dir before the task starts, so a run dir that cannot be claimed
(:func:`~sim2real.experiment.runner.rundir.check_run_dir`: it holds a run, another process holds it, it is a file
or cannot be written) must be refused before that: :class:`RunDirGuard` does it when the run or sweep starts, and
notes which folders Hydra is about to create, so that a run refused later leaves none of them behind.

A ``-m`` sweep reports at its end which of its jobs ran and which were skipped (refused: a bad value, a job dir in
use by another sweep or already holding a run), and exits 2 if any was skipped, after the others have run. Each job
writes a note into ``<sweep dir>/.sweep_jobs/<sweep id>/``, whichever process or machine runs it (the id reaches
the jobs through the environment variable :data:`SWEEP_ID_ENV`), so two sweeps into one sweep dir each report
their own jobs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from sim2real.experiment.runformat.layout import RECORD_FILES
from sim2real.experiment.runner.rundir import RunDirRefused, check_run_dir, discard_unrecorded, new_folders, unwritable

SWEEP_JOBS = ".sweep_jobs"
#: the environment variable that names the sweep a job belongs to (set by the sweep's process, inherited by jobs)
SWEEP_ID_ENV = "SIM2REAL_SWEEP_ID"
REFUSED_EXIT = 2
_RAN, _SKIPPED = "ran", "skipped"

#: run dir -> the folders Hydra creates for it in this process (what a refused run removes again)
_NEW_FOLDERS: dict[Path, list[Path]] = {}


def created_folders(run_dir: Path) -> list[Path]:
    """The folders this process's Hydra run created for ``run_dir`` (the run dir itself and empty dated parents)."""
    return _NEW_FOLDERS.get(Path(os.path.abspath(run_dir)), [])


def discard_hydra_leftovers() -> None:
    """Remove the run dirs (and the folders made for them) that Hydra created in this process for runs that
    recorded nothing: a stop signal in Hydra's own work, before the run started."""
    for run_dir, created in _NEW_FOLDERS.items():
        discard_unrecorded(run_dir, created=created)


def _notes(sweep_dir: Path) -> Path:
    sweep_id = os.environ.get(SWEEP_ID_ENV, "")
    return sweep_dir / SWEEP_JOBS / (sweep_id or "unnamed")


def record_job(sweep_dir: Path, job_num: int, message: str = "", *, skipped: bool) -> None:
    """Note that job ``job_num`` of the sweep in ``sweep_dir`` ran or was skipped (read by :class:`RunDirGuard`)."""
    folder = _notes(sweep_dir)
    folder.mkdir(parents=True, exist_ok=True)
    kind = _SKIPPED if skipped else _RAN
    (folder / f"{job_num:06d}.{kind}.txt").write_text(message + "\n", encoding="utf-8")


def _refuse(program: str, message: str) -> None:
    print(f"{program}: refused: {message}", file=sys.stderr)
    sys.exit(REFUSED_EXIT)


class RunDirGuard(Callback):
    """Refuses a run dir or sweep dir that cannot be claimed before Hydra writes into it; reports a sweep's jobs."""

    def __init__(self, program: str = "sim2real-train") -> None:
        self.program = program
        self._new_sweep_folders: list[Path] = []

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        if OmegaConf.select(config, "resume") not in (None, ""):
            return  # refused by the task with its own message, before anything is written
        run_dir = Path(str(OmegaConf.select(config, "hydra.run.dir")))
        try:
            check_run_dir(run_dir)
        except RunDirRefused as err:
            _refuse(self.program, str(err))
        _NEW_FOLDERS[Path(os.path.abspath(run_dir))] = new_folders(run_dir)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(OmegaConf.select(config, "hydra.sweep.dir")))
        if why := unwritable(sweep_dir):  # a file or an unwritable place (no lock: sweeps may share a sweep dir)
            _refuse(self.program, f"{why}: choose another hydra.sweep.dir. Nothing was changed")
        held = sorted({p for name in RECORD_FILES for p in sweep_dir.glob(f"*/{name}")}) if sweep_dir.is_dir() else []
        if held:
            _refuse(
                self.program,
                f"hydra.sweep.dir = {sweep_dir} already holds runs ({held[0]}{', ...' if len(held) > 1 else ''}): "
                "a new sweep would reuse their job dirs. Choose another hydra.sweep.dir, or continue a stopped job "
                "with resume=<job dir>. Nothing was changed",
            )
        os.environ[SWEEP_ID_ENV] = f"{socket.gethostname()}-{os.getpid()}-{time.time_ns()}"
        self._new_sweep_folders = new_folders(sweep_dir)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(OmegaConf.select(config, "hydra.sweep.dir")))
        folder = _notes(sweep_dir)
        notes = {p.name: p.read_text(encoding="utf-8").strip() for p in sorted(folder.glob("*.txt"))}
        shutil.rmtree(folder, ignore_errors=True)
        with contextlib.suppress(OSError):  # other sweeps' notes are in it: leave it
            (sweep_dir / SWEEP_JOBS).rmdir()
        os.environ.pop(SWEEP_ID_ENV, None)
        ran = [int(name.split(".")[0]) for name in notes if f".{_RAN}." in name]
        skipped = [text for name, text in notes.items() if f".{_SKIPPED}." in name]
        if skipped and not ran:  # nothing was recorded: no sweep dir is left (nor the dated folders made for it)
            (sweep_dir / "multirun.yaml").unlink(missing_ok=True)
            for created in self._new_sweep_folders:
                with contextlib.suppress(OSError):
                    created.rmdir()
        if skipped:
            lines = "\n  ".join(skipped)
            ran_text = f"job(s) {', '.join(map(str, ran))} ran" if ran else "no job ran"
            _refuse(self.program, f"{len(skipped)} job(s) of this sweep were skipped ({ran_text}):\n  {lines}")
