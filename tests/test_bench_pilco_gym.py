"""scripts/bench_pilco_gym.py: its runs are sim2real-train's runs, and it reports the runner's own test."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from support.scripts import load_script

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
    return load_script("bench_pilco_gym", register=True)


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


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tasks", "nosuch"], "Could not find 'task/nosuch' (available: arena, cartpole"),
        (["--tasks", "pendulum", "--preset", "dqn"], "not a Deep PILCO preset"),
        (["--tasks", "pendulum", "--episodes", "0"], "--episodes = 0 must be >= 1"),
        (["--tasks", "pendulum", "--set", "particles=1"], "algo.particles = 1 must be at least 2"),
        (["--tasks", "arena"], "the arena has its own benchmark"),
    ],
)
def test_bad_inputs_stop_with_one_line_naming_them(args, message, capsys):
    bench = load_bench()
    with pytest.raises(SystemExit) as stop:
        bench.main([*args, "--dry-run"])
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_bad_numbers_are_refused_by_the_parser(capsys):
    bench = load_bench()
    for args in (["--seeds", "3-x"], ["--jobs", "0"], ["--eval-episodes", "-1"], ["--config-dir", "/nonexistent"]):
        with pytest.raises(SystemExit) as stop:
            bench.parse_args(args)
        assert stop.value.code == 2


def test_dry_run_plans_a_task_from_a_config_dir(tmp_path, capsys):
    (tmp_path / "task").mkdir()
    (tmp_path / "task" / "mine.yaml").write_text("name: mine\nenv_id: Acrobot-v1\nmodel: my_tasks:acrobot\n")
    bench = load_bench()
    bench.main(["--tasks", "mine", "--config-dir", str(tmp_path), "--seeds", "3-4", "--preset", "pilco_balance",
                "--dry-run"])  # fmt: skip
    jobs = json.loads(capsys.readouterr().out.splitlines()[-1])["jobs"]
    assert [job["seed"] for job in jobs] == [3, 4]
    assert {job["threshold"] for job in jobs} == {-100.0}  # Acrobot-v1's registered reward_threshold
