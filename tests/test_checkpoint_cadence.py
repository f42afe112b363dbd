"""Sparse checkpoints on a simulator (``output.checkpoint_every_s``): a stop or a kill leaves the files at (or cut
back to) the last checkpoint, and resume gives the rows of a run that never stopped."""

from __future__ import annotations

import pandas as pd
import pytest
from support.cli import killed_train

import sim2real.experiment.runner.run as run_module
from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import RobotEmulator
from sim2real.experiment.factory import build_world
from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runner.run import _checkpoint_due
from sim2real.robots.sim import SimParams

TIMED = ["compute_s", "wall_s"]  # measured clocks: the only columns that differ between two runs
#: an hour between checkpoints: within these runs only the first episode and each phase's end are checkpointed
ARGS = ["algo=random", "backend=twin", "gap=mild", "seed=5", "train.episodes=16", "eval.episodes=2",
        "output.progress=false", "output.checkpoint_every_s=3600"]  # fmt: skip


def assert_same_rows(run_dir, reference_dir) -> None:
    for name in ("episodes.csv", "steps.csv"):
        got, expected = (pd.read_csv(d / name).drop(columns=TIMED, errors="ignore") for d in (run_dir, reference_dir))
        pd.testing.assert_frame_equal(got, expected)


def test_a_stop_cuts_back_to_the_last_sparse_checkpoint_and_resume_gives_the_same_rows(
    train_cli, tmp_path, monkeypatch, capsys
):
    assert train_cli([*ARGS, f"hydra.run.dir={tmp_path / 'reference'}"]) == 0
    calls = {"n": 0}
    real_run_episode = run_module.run_episode

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 6:  # five finished episodes, only the first checkpointed
            raise KeyboardInterrupt
        return real_run_episode(*args, **kwargs)

    monkeypatch.setattr(run_module, "run_episode", interrupted)
    run_dir = tmp_path / "run"
    capsys.readouterr()
    assert train_cli([*ARGS, f"hydra.run.dir={run_dir}"]) == 130
    assert "the 1 finished episode(s) are kept" in capsys.readouterr().out  # the checkpointed ones, not five
    assert load_checkpoint(run_dir)["position"].episode == 1
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 1  # the files cut back to that checkpoint
    monkeypatch.setattr(run_module, "run_episode", real_run_episode)
    assert train_cli([f"resume={run_dir}"]) == 0
    assert_same_rows(run_dir, tmp_path / "reference")
    assert load_checkpoint(run_dir)["position"].phase == "done"  # the end is always checkpointed


def test_a_sigkill_after_the_last_sparse_checkpoint_resumes_to_the_same_rows(train_cli, tmp_path):
    run_dir = tmp_path / "run"
    killed_train(ARGS, run_dir, tmp_path, after_step_rows=4 * 10 + 3)  # 3 steps into the fifth episode
    position = load_checkpoint(run_dir)["position"]
    finished = len(pd.read_csv(run_dir / "episodes.csv"))
    assert (position.phase, position.episode) == ("train", 1)  # only the first episode was checkpointed ...
    assert finished == 4  # ... and the kill left finished rows after it (and a partial episode)
    assert train_cli([f"resume={run_dir}"]) == 0  # in this process: quicker, same code path
    assert list(pd.read_csv(run_dir / "setup.csv")["resumed_at"]) == [0, 1]  # resumed from the checkpoint
    assert train_cli([*ARGS, f"hydra.run.dir={tmp_path / 'reference'}"]) == 0
    assert_same_rows(run_dir, tmp_path / "reference")


@pytest.mark.parametrize(
    ("every", "saved", "phase_ended", "due"),
    [
        (0.0, 10.0, False, True),  # every episode (the default, and always on a robot)
        (30.0, None, False, True),  # this process's first episode
        (30.0, 10.0, True, True),  # the end of a phase
        (30.0, 1e18, False, False),  # a checkpoint was written just now (saved in the future of perf_counter)
    ],
)
def test_when_a_checkpoint_is_due(every, saved, phase_ended, due):
    assert _checkpoint_due(every=every, saved=saved, phase_ended=phase_ended) is due


def test_a_robot_checkpoints_every_episode_whatever_the_cadence(train_cli, tmp_path, capsys):
    """Against the robot emulator (the ROS backend measures time): a lost robot keeps every finished episode."""
    world = build_world(arena="icra2019", case="1v2")
    with RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, publish_hz=50.0) as emulator:
        emulator.faults.drop_after_goals = 34  # during the fourth episode or later (at most 11 drives per episode)
        emulator.faults.down_s = float("inf")
        args = ["algo=random", "case=1v2", "backend=ros", "backend.host=127.0.0.1", f"backend.port={emulator.port}",
                "backend.settle_s=0.0", "backend.reconnect_initial_s=0.1", "backend.reconnect_budget_s=0.5",
                "backend.scan_timeout_s=1.0", "backend.pose_timeout_s=1.0", "train.episodes=8", "eval.episodes=0",
                "seed=2", "output.progress=false", "output.checkpoint_every_s=3600"]  # fmt: skip
        assert train_cli([*args, f"hydra.run.dir={tmp_path / 'run'}"]) == 3  # the robot was lost
    kept = len(pd.read_csv(tmp_path / "run" / "episodes.csv"))
    assert 3 <= kept < 8 and load_checkpoint(tmp_path / "run")["position"].episode == kept
    assert f"the {kept} finished episode(s) are kept" in capsys.readouterr().out
