"""A full disk, a read-only one, a run dir that is a file: one clear message, the documented exit code, nothing
lost. The faults are made by patching the write that fails (no disk is filled, nothing is remounted)."""

from __future__ import annotations

import errno
import logging
import os
from pathlib import Path

import pandas as pd
import pytest

from sim2real.apps.logfile import RunLogHandler
from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runformat.tables import RunFileWriteError, writing
from sim2real.experiment.runner import rundir

DQN = ["algo=dqn", "algo.hidden_sizes=[16,16]", "algo.buffer_size=200", "seed=5", "train.episodes=3",
       "eval.episodes=1", "output.progress=false"]  # fmt: skip
TIMED = ["compute_s", "exec_s", "wall_s", "reset_s"]


def full_disk_at(monkeypatch, call: int) -> None:
    """The ``call``-th fsync (one per checkpoint) and every later one fail as on a full disk."""
    real, calls = os.fsync, {"n": 0}

    def fsync(fd: int) -> None:
        calls["n"] += 1
        if calls["n"] >= call:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)


def test_a_full_disk_at_the_first_checkpoint_leaves_nothing_and_the_run_starts_again(train_cli, tmp_path, capsys):
    run_dir = tmp_path / "run"
    with pytest.MonkeyPatch.context() as patch:
        full_disk_at(patch, 1)
        assert train_cli([*DQN, f"hydra.run.dir={run_dir}"]) == 3
    err = capsys.readouterr().err
    assert f"cannot write {run_dir / '.checkpoint.pt.tmp'}: No space left on device (free some space)" in err
    assert "no episode had finished, so nothing was recorded" in err and "Traceback" not in err
    assert not run_dir.exists()  # no temporary checkpoint filling the disk, no half run refusing a restart
    assert train_cli([*DQN, f"hydra.run.dir={run_dir}"]) == 0  # once there is space: the same command
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 4


def test_a_full_disk_later_keeps_the_last_checkpoint_and_resume_is_exact(train_cli, tmp_path, capsys):
    reference = tmp_path / "reference"
    assert train_cli([*DQN, f"hydra.run.dir={reference}"]) == 0
    run_dir = tmp_path / "run"
    with pytest.MonkeyPatch.context() as patch:
        full_disk_at(patch, 3)  # the third episode's checkpoint
        assert train_cli([*DQN, f"hydra.run.dir={run_dir}"]) == 3
    out = capsys.readouterr().out
    assert "No space left on device" in out and f"Continue with: sim2real-train resume={run_dir}" in out
    assert not (run_dir / ".checkpoint.pt.tmp").exists()
    assert load_checkpoint(run_dir)["position"].episode == 2 and len(pd.read_csv(run_dir / "episodes.csv")) == 2
    assert train_cli([f"resume={run_dir}"]) == 0
    resumed, expected = pd.read_csv(run_dir / "episodes.csv"), pd.read_csv(reference / "episodes.csv")
    pd.testing.assert_frame_equal(resumed.drop(columns=TIMED), expected.drop(columns=TIMED))


def test_a_failed_row_write_stops_the_run_and_keeps_what_was_checkpointed(train_cli, tmp_path, capsys, monkeypatch):
    from sim2real.experiment.runformat import tables

    original, rows = tables.CsvTable.write, {"n": 0}

    def write(self, row) -> None:
        if self.path.name == "steps.csv":
            rows["n"] += 1
            if rows["n"] > 15:  # in the second episode
                with writing(self.path):
                    raise OSError(errno.EROFS, "Read-only file system")
        original(self, row)

    monkeypatch.setattr(tables.CsvTable, "write", write)
    run_dir = tmp_path / "run"
    assert train_cli([*DQN, f"hydra.run.dir={run_dir}"]) == 3
    out = capsys.readouterr().out
    assert f"cannot write {run_dir / 'steps.csv'}: Read-only file system (use a writable disk)" in out
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 1 and len(pd.read_csv(run_dir / "steps.csv")) == 10


def test_a_run_dir_that_is_a_file_is_refused_and_left_alone(train_cli, tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("mine\n")
    assert train_cli([*DQN, f"hydra.run.dir={taken}"]) == 2
    assert f"refused: {taken} is a file, not a directory" in capsys.readouterr().err
    assert train_cli(["-m", *DQN, f"hydra.sweep.dir={taken}"]) == 2
    assert f"{taken} is a file, not a directory: choose another hydra.sweep.dir" in capsys.readouterr().err
    assert taken.read_text() == "mine\n"
    assert train_cli([f"resume={taken}"]) == 2
    assert f"resume={taken}: not a directory" in capsys.readouterr().err


def read_only(monkeypatch, below: Path) -> None:
    """Everything at or below ``below`` is on a read-only file system (for the run dir checks)."""
    real_access, real_statvfs = os.access, os.statvfs

    def inside(path) -> bool:
        return Path(os.path.abspath(path)).is_relative_to(below)

    class ReadOnly:
        f_flag = os.ST_RDONLY

    monkeypatch.setattr(rundir.os, "access", lambda p, mode: False if inside(p) else real_access(p, mode))
    monkeypatch.setattr(rundir.os, "statvfs", lambda p: ReadOnly() if inside(p) else real_statvfs(p))


def test_a_read_only_place_is_refused_before_anything_is_written(train_cli, tmp_path, capsys, monkeypatch):
    finished = tmp_path / "finished"
    assert train_cli([*DQN, "train.episodes=1", "eval.episodes=0", f"hydra.run.dir={finished}"]) == 0
    before = {p: p.read_bytes() for p in finished.rglob("*") if p.is_file() and p.name != ".run.lock"}
    read_only(monkeypatch, tmp_path)
    assert train_cli([*DQN, f"hydra.run.dir={tmp_path / 'new' / 'run'}"]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path} is on a read-only file system, so {tmp_path / 'new' / 'run'} cannot be created" in err
    assert not (tmp_path / "new").exists()
    assert train_cli([f"resume={finished}"]) == 2
    assert f"resume={finished}: {finished} is on a read-only file system" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in before} == before


def test_a_log_file_that_cannot_be_written_is_reported_once(tmp_path, capsys):
    handler = RunLogHandler(tmp_path / "train.log")

    class FullDisk:
        def write(self, text: str) -> None:
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self) -> None:
            pass

    handler.stream = FullDisk()  # type: ignore[assignment]
    logger = logging.getLogger("sim2real.test.full_disk")
    logger.propagate = False  # only this handler (the suite's earlier runs configured the root logger)
    logger.addHandler(handler)
    try:
        for i in range(5):
            logger.warning("line %d", i)
    finally:
        logger.removeHandler(handler)
    err = capsys.readouterr().err
    assert err.count("cannot write") == 1 and "No space left on device" in err and "Traceback" not in err


def test_write_errors_name_the_file_and_the_remedy(tmp_path):
    with pytest.raises(RunFileWriteError) as failed, writing(tmp_path / "episodes.csv"):
        raise OSError(errno.EDQUOT, "Disk quota exceeded")
    assert str(failed.value) == f"cannot write {tmp_path / 'episodes.csv'}: Disk quota exceeded (free some space)"
    assert failed.value.errno == errno.EDQUOT
