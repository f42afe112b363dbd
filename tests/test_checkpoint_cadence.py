"""Sparse checkpoints on a simulator (``output.checkpoint_every_s``): a stop cuts back to the last checkpoint, and
resume gives the rows of a run that never stopped."""

from __future__ import annotations

import pandas as pd
import pytest

import sim2real.experiment.runner.run as run_module
from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runner.run import _checkpoint_due

TIMED = ["compute_s", "wall_s"]
ARGS = ["algo=random", "backend=twin", "gap=mild", "seed=5", "train.episodes=9", "eval.episodes=2",
        "output.progress=false", "output.checkpoint_every_s=3600"]  # fmt: skip


def test_a_stop_cuts_back_to_the_last_sparse_checkpoint_and_resume_gives_the_same_rows(
    train_cli, tmp_path, monkeypatch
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
    assert train_cli([*ARGS, f"hydra.run.dir={run_dir}"]) == 130
    assert load_checkpoint(run_dir)["position"].episode == 1
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 1  # the files cut back to that checkpoint
    monkeypatch.setattr(run_module, "run_episode", real_run_episode)
    assert train_cli([f"resume={run_dir}"]) == 0
    for name in ("episodes.csv", "steps.csv"):
        got, expected = (pd.read_csv(d / name) for d in (run_dir, tmp_path / "reference"))
        pd.testing.assert_frame_equal(
            got.drop(columns=TIMED, errors="ignore"), expected.drop(columns=TIMED, errors="ignore")
        )
    assert load_checkpoint(run_dir)["position"].phase == "done"  # the end is always checkpointed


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


def test_a_robot_checkpoints_every_episode_whatever_the_cadence():
    class Robot:  # an env whose backend measures time, as the ROS backend does
        measures_time = True

        @property
        def unwrapped(self):
            return self

    class Simulator(Robot):
        measures_time = False

    assert run_module._measures_time(Robot()) and not run_module._measures_time(Simulator())
