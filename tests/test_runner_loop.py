"""The runner's loop, clocks and CSVs, in this process: column meanings, seeding, a robot that goes away."""

import dataclasses
import io
import logging

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_module
from support.robots import VanishingRobot

from sim2real.experiment.config.schema import register_configs
from sim2real.experiment.factory import build_run
from sim2real.experiment.runner.progress import Progress
from sim2real.experiment.runner.run import RunStopped, run_training
from sim2real.robots.base import RobotUnavailable

register_configs()
TIMED = ["compute_s", "wall_s"]


def make_run(run_dir, *overrides):
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        cfg = compose("config", overrides=["output.progress=false", *overrides])
    run_dir.mkdir(parents=True, exist_ok=True)
    return build_run(cfg, run_dir)


def train(run_dir, *overrides, resume=False):
    spec, env, agent = make_run(run_dir, *overrides)
    run_training(spec, env, agent, resume=resume)
    return pd.read_csv(run_dir / "episodes.csv"), pd.read_csv(run_dir / "steps.csv")


def test_columns_add_up(tmp_path):
    episodes, steps = train(tmp_path / "run", "algo=dqn", "algo.hidden_sizes=[16,16]", "backend=twin",
                            "train.episodes=4", "eval.episodes=2")  # fmt: skip
    per_episode = steps.groupby(["phase", "episode"], sort=False)
    assert np.allclose(per_episode["exec_s"].sum().to_numpy(), episodes["exec_s"], atol=1e-5)
    assert np.allclose(per_episode["reward"].sum().to_numpy(), episodes["reward"])
    assert (per_episode["reached"].apply(lambda r: int((r == 0).sum())).to_numpy() == episodes["failed_moves"]).all()
    assert np.allclose(episodes["wall_s"], (episodes["compute_s"] + episodes["exec_s"]).cumsum(), atol=1e-5)
    assert (episodes["compute_s"] > 0).all() and (episodes["reset_s"] == 0).all()  # simulated resets are free
    assert (episodes["n_iterations"] == 10).all() and set(episodes["optimal_reward"]) == {8.0}
    # twin: 1 m moves at 0.25 m/s + 2 s planning + 4 s settling = 10 s robot clock, real time, jittered
    assert 5 < steps["exec_s"].median() < 15
    assert steps["true_visible"].between(0, 2).all() and steps["detected"].between(0, 3).all()
    assert ((steps["outcome"] == "reached") == (steps["reached"] == 1)).all()  # why a move failed, next to reached
    assert set(steps["outcome"]) <= {"reached", "blocked", "off_field", "nav_failed"}
    assert list(steps.columns).index("outcome") == list(steps.columns).index("reached") + 1
    assert b"\r" not in (tmp_path / "run" / "steps.csv").read_bytes()  # plain \n line ends
    diagnostics = pd.read_json(tmp_path / "run" / "diagnostics.jsonl", lines=True)
    assert list(diagnostics["episode"]) == [0, 1, 2, 3] and set(diagnostics["phase"]) == {"train"}
    assert (diagnostics["loss"] > 0).all()  # DQN's mean TD loss of each episode


def test_same_seed_same_rows_other_seed_other_rows(tmp_path):
    args = ["algo=dqn", "algo.hidden_sizes=[16,16]", "train.episodes=3", "eval.episodes=1"]
    a, a_steps = train(tmp_path / "a", "seed=11", *args)
    b, b_steps = train(tmp_path / "b", "seed=11", *args)
    _, c_steps = train(tmp_path / "c", "seed=12", *args)
    pd.testing.assert_frame_equal(a.drop(columns=TIMED), b.drop(columns=TIMED))
    pd.testing.assert_frame_equal(a_steps, b_steps)
    assert not a_steps[["est_x", "est_y"]].equals(c_steps[["est_x", "est_y"]])


STOPS = [  # Ctrl-C: Python raises KeyboardInterrupt wherever the main thread is, here inside a move
    ("random", RobotUnavailable("rosbridge connection lost (test)"), 3, "rosbridge connection lost"),
    ("dqn", RobotUnavailable("rosbridge connection lost (test)"), 3, "rosbridge connection lost"),
    ("dqn", KeyboardInterrupt(), 130, "interrupted (Ctrl-C)"),
]


@pytest.mark.parametrize(("algo", "error", "exit_code", "message"), STOPS)
def test_a_stop_keeps_finished_episodes_and_resume_completes_them(tmp_path, algo, error, exit_code, message):
    args = [f"algo={algo}", "seed=2", "train.episodes=4", "eval.episodes=1"]
    args += ["algo.hidden_sizes=[16,16]"] if algo == "dqn" else []
    reference, reference_steps = train(tmp_path / "reference", *args)
    spec, env, agent = make_run(tmp_path / "run", *args)
    env.backend = VanishingRobot(env.backend, fail_at=25, error=error)  # two episodes and five moves into the third
    with pytest.raises(RunStopped) as stopped:
        run_training(spec, env, agent)
    assert stopped.value.exit_code == exit_code
    assert message in str(stopped.value) and f"sim2real-train resume={tmp_path / 'run'}" in str(stopped.value)
    assert len(pd.read_csv(tmp_path / "run" / "episodes.csv")) == 2
    assert len(pd.read_csv(tmp_path / "run" / "steps.csv")) == 20
    episodes, steps = train(tmp_path / "run", *args, resume=True)
    pd.testing.assert_frame_equal(episodes.drop(columns=TIMED), reference.drop(columns=TIMED))
    pd.testing.assert_frame_equal(steps, reference_steps)
    diagnostics = [(tmp_path / d / "diagnostics.jsonl").read_text() for d in ("run", "reference")]
    assert diagnostics[0] == diagnostics[1] and diagnostics[0].count("\n") == 4


def test_zero_test_episodes_end_after_training(tmp_path):
    episodes, _ = train(tmp_path / "run", "algo=random", "train.episodes=2", "eval.episodes=0")
    assert list(episodes["phase"]) == ["train", "train"]


def test_spec_labels_come_from_the_config(tmp_path):
    spec, _, _ = make_run(tmp_path / "run", "algo=random", "case=1v1", "backend=twin", "seed=5")
    assert spec.labels == {"algo": "random", "case": "1v1", "backend": "twin", "seed": 5}
    assert dataclasses.replace(spec).optimal_reward == 8.0


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_plain_lines_without_a_terminal_and_a_bar_on_one(caplog):
    caplog.set_level(logging.INFO, logger="sim2real.train")
    pipe = io.StringIO()
    progress = Progress(total=4, done=0, enabled=True, log_every=2, stream=pipe)
    for episode in range(4):
        progress.update("train", episode, 3.0, 0.5 * episode, 10.0 * episode)
    progress.close()
    assert pipe.getvalue() == ""  # nothing, let alone escape codes, goes to a pipe
    lines = [r.getMessage() for r in caplog.records]
    assert lines == [
        "train episode 1 (2/4): reward 3, compute 0.50 s, exec 10.0 s so far",
        "train episode 3 (4/4): reward 3, compute 1.50 s, exec 30.0 s so far",
    ]
    terminal = FakeTerminal()
    progress = Progress(total=2, done=1, enabled=True, log_every=2, stream=terminal)
    progress.update("test", 0, 7.0, 1.25, 99.0)
    progress.close()
    assert "2/2" in terminal.getvalue() and "reward=7" in terminal.getvalue() and "compute=1.25s" in terminal.getvalue()
