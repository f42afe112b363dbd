"""Ground truth beside the detector's reward: the episodes.csv columns, the field's true optimum, and runs written
before the columns existed (read by the plots, resumed in their own format)."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
import torch
from hydra import compose, initialize_config_module
from support.robots import VanishingRobot

from sim2real.envs.oracle import field_visibility_map, solve_field_truth, visibility_map
from sim2real.experiment.config.presets import preset
from sim2real.experiment.config.schema import register_configs
from sim2real.experiment.factory import build_arena_env, build_run
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, GROUND_TRUTH_COLUMNS
from sim2real.experiment.runformat.tables import read_table
from sim2real.experiment.runner.run import CannotResume, RunStopped, run_training
from sim2real.robots.base import RobotUnavailable

register_configs()
TIMED = ["compute_s", "wall_s"]
LEGACY = [c for c in EPISODE_COLUMNS if c not in GROUND_TRUTH_COLUMNS]


def make_run(run_dir, *overrides):
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        cfg = compose("config", overrides=["output.progress=false", *overrides])
    run_dir.mkdir(parents=True, exist_ok=True)
    return build_run(cfg, run_dir)


def train(run_dir, *overrides, resume=False, wrap=None):
    spec, env, agent = make_run(run_dir, *overrides)
    if wrap is not None:
        env.unwrapped.backend = wrap(env.unwrapped.backend)
    run_training(spec, env, agent, resume=resume)
    return pd.read_csv(run_dir / "episodes.csv"), pd.read_csv(run_dir / "steps.csv")


class WithoutTruth:
    """A simulated robot that reports no ground truth, as a real robot does."""

    def __init__(self, backend) -> None:
        self.backend, self.real_time_factor, self.measures_time = backend, backend.real_time_factor, False

    def reset(self, start, seed=None):
        return dataclasses.replace(self.backend.reset(start, seed), true_pose=None, true_visible=None)

    def move_to(self, goal):
        return dataclasses.replace(self.backend.move_to(goal), true_pose=None, true_visible=None)

    def close(self):
        pass


def _vanishing(backend):
    """The robot goes away after 25 moves."""
    return VanishingRobot(backend, fail_at=25, error=RobotUnavailable("gone (test)"))


def test_the_columns_count_ground_truth_and_the_detectors_confusion(tmp_path):
    # the strong gap: clutter, unknown boxes and moved enemies make the detector and ground truth disagree
    episodes, steps = train(tmp_path / "run", "algo=random", "case=1v2", "backend=twin", "gap=strong",
                            "backend.gap.seed=1", "train.episodes=30", "eval.episodes=2")  # fmt: skip
    assert list(episodes.columns[2:6]) == ["reward", "true_reward", "false_pos", "false_neg"]
    truth = (steps["true_visible"] == 2).astype(int)
    rewarded = steps["reward"] == 1
    steps = steps.assign(truth=truth, fp=rewarded & (truth == 0), fn=~rewarded & (truth == 1))
    per_episode = steps.groupby(["phase", "episode"], sort=False)[["truth", "fp", "fn"]].sum()
    assert (per_episode["truth"].to_numpy() == episodes["true_reward"]).all()
    assert (per_episode["fp"].to_numpy() == episodes["false_pos"]).all()
    assert (per_episode["fn"].to_numpy() == episodes["false_neg"]).all()
    # the detector's true positives, counted from either side
    assert (episodes["reward"] - episodes["false_pos"] == episodes["true_reward"] - episodes["false_neg"]).all()
    assert episodes["false_pos"].sum() > 0  # the strong field fools the detector somewhere


def test_no_ground_truth_leaves_the_columns_empty(tmp_path):
    robot, _ = train(tmp_path / "robot", "algo=random", "train.episodes=2", "eval.episodes=1", wrap=WithoutTruth)
    task, _ = train(tmp_path / "task", "task=cartpole", "algo=random", "train.episodes=2", "eval.episodes=1")
    for episodes in (robot, task):
        assert episodes[list(GROUND_TRUTH_COLUMNS)].isna().all().all()
        assert episodes["reward"].notna().all()


def test_the_true_optimum_of_a_field(tmp_path):
    plain = build_arena_env(case="1v2", backend="twin")
    field = plain.backend.field
    assert (field_visibility_map(plain.world, field) == visibility_map(plain.world, plain.lidar)).all()
    assert plain.true_optimum().reward == plain.oracle.reward == 8.0  # no gap: the detector's optimum
    gapped = build_arena_env(case="1v2", backend={**preset("backend", "twin"), "gap": preset("gap", "strong")})
    assert solve_field_truth(gapped.world, gapped.backend.field).reward == gapped.true_optimum().reward
    make_run(tmp_path / "run", "case=1v2", "backend=twin", "gap=strong")
    record = pd.read_json(tmp_path / "run" / "field.json", typ="series")
    assert record["true_optimum"] == gapped.true_optimum().reward


def _as_legacy(run_dir) -> None:
    """Rewrite a stopped run as the previous version wrote it: episodes.csv without the ground-truth columns, its
    checkpoint recording that file's size."""
    path = run_dir / "episodes.csv"
    pd.read_csv(path)[LEGACY].to_csv(path, index=False, lineterminator="\n", float_format="%.6f")
    payload = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    payload["position"]["episodes_bytes"] = path.stat().st_size
    torch.save(payload, run_dir / "checkpoint.pt")


def test_a_run_written_before_the_columns_resumes_in_its_own_format(tmp_path):
    args = ["algo=random", "backend=twin", "seed=4", "train.episodes=4", "eval.episodes=1"]
    reference, reference_steps = train(tmp_path / "reference", *args)
    with pytest.raises(RunStopped):
        train(tmp_path / "run", *args, wrap=_vanishing)
    _as_legacy(tmp_path / "run")
    episodes, steps = train(tmp_path / "run", *args, resume=True)
    assert list(episodes.columns) == LEGACY  # its own header, the new columns left out of the appended rows
    untimed = [c for c in LEGACY if c not in TIMED]
    pd.testing.assert_frame_equal(episodes[untimed], reference[untimed], check_dtype=False, atol=1e-6)
    pd.testing.assert_frame_equal(steps, reference_steps)
    read = read_table(tmp_path / "run" / "episodes.csv", EPISODE_COLUMNS, ("episode",), [], GROUND_TRUTH_COLUMNS)
    assert read[list(GROUND_TRUTH_COLUMNS)].isna().all().all() and len(read) == 5  # as the plots read it


def test_a_header_of_another_schema_is_refused_before_anything_changes(tmp_path):
    args = ["algo=random", "seed=4", "train.episodes=4", "eval.episodes=1"]
    with pytest.raises(RunStopped):
        train(tmp_path / "run", *args, wrap=_vanishing)
    path = tmp_path / "run" / "episodes.csv"
    text = path.read_text().replace("false_neg", "false_nah", 1)
    path.write_text(text)
    with pytest.raises(CannotResume, match=r"episodes\.csv: its header is not this version's columns"):
        train(tmp_path / "run", *args, resume=True)
    assert path.read_text() == text
    assert np.isfinite(pd.read_csv(path)["false_nah"]).all()
