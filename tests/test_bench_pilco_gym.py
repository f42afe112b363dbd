"""scripts/bench_pilco_gym.py: its runs are sim2real-train's runs, and it reports the runner's own test."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_pilco_gym.py"
#: a few seconds of learning: small nets, few steps, eager
TINY = {
    "model_iterations": 3,
    "policy_iterations": 2,
    "policy_restarts": 0,
    "particles": 4,
    "horizon": 5,
    "hidden": [16, 16],
    "policy_hidden": [8],
    "compile": "false",
}


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_pilco_gym", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_pilco_gym"] = module
    spec.loader.exec_module(module)
    return module


def test_seed_lists():
    bench = load_bench()
    assert bench.parse_seeds("3") == [0, 1, 2]
    assert bench.parse_seeds("3", first=4) == [4, 5, 6]
    assert bench.parse_seeds("3-6") == [3, 4, 5, 6]
    assert bench.parse_seeds("1,5") == [1, 5]
    assert bench.per_task(["10", "pendulum=20"], "pendulum", 5) == 20
    assert bench.per_task(["10", "pendulum=20"], "cartpole", 5) == 10
    assert bench.per_task([], "cartpole", 5) == 5


def test_the_benchmark_reports_the_runners_own_test(train_cli, tmp_path):
    """The benchmark's runner_test is what sim2real-train writes as its test rows, for the same settings."""
    bench = load_bench()
    overrides = ["task.episode_length=12"]
    algo_args = [f"algo.{k}={json.dumps(v)}" for k, v in TINY.items()]
    args = ["task=pendulum", "algo=pilco_control", "seed=4", "train.episodes=3", "eval.episodes=3", *overrides]
    assert train_cli([*args, *algo_args, f"hydra.run.dir={tmp_path / 'run'}"]) == 0
    episodes = pd.read_csv(tmp_path / "run" / "episodes.csv")
    job = {
        "task": "pendulum", "seed": 4, "episodes": 3, "preset": "pilco_control", "threshold": -200.0, "solved": None,
        "eval_episodes": 3, "fixed_starts": 2, "algo": TINY, "overrides": overrides, "config_dir": None,
    }  # fmt: skip
    record = bench.run_task(job)
    assert record["train_returns"] == pytest.approx(episodes[episodes.phase == "train"].reward.tolist(), abs=0.01)
    assert record["runner_test"] == pytest.approx(episodes[episodes.phase == "test"].reward.tolist(), abs=0.1)
    assert len(record["fixed_test_returns"]) == 3  # random_episodes = 1: every episode learns
    summary = bench.summarise([record], [job])["pendulum"]
    assert summary["runner_test_mean"] == [record["runner_test_mean"]]
    assert summary["runner_test_min"] == [min(record["runner_test"])]
