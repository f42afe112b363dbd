"""scripts/pendulum_optimum.py: its dynamics are Gymnasium's Pendulum-v1 step for step, and its grid policy's
return is one that the env itself gives (a coarse grid; nothing here is timed)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from support.scripts import load_script


def test_the_dynamics_and_cost_are_gymnasiums_pendulum() -> None:
    script = load_script("pendulum_optimum")
    env = gym.make("Pendulum-v1")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(50):
        angle, speed, torque = rng.uniform(-4, 4), rng.uniform(-8, 8), rng.uniform(-2, 2)
        env.unwrapped.state = np.array([angle, speed])
        _, reward, *_ = env.step(np.array([torque], dtype=np.float32))
        next_angle, next_speed, cost = script.dynamics(np.asarray(angle), np.asarray(speed), np.float32(torque))
        assert -cost == pytest.approx(reward, rel=1e-5, abs=1e-6)
        assert [float(next_angle), float(next_speed)] == pytest.approx(list(env.unwrapped.state), abs=1e-5)


def test_a_coarse_grid_swings_up_from_hanging_down(capsys) -> None:
    script = load_script("pendulum_optimum")
    script.main(["--angles", "91", "--velocities", "41", "--torques", "9", "--starts", "3"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # hanging at rest for all 200 steps would cost pi^2 per step (-1,974); a swing-up and hold costs far less
    assert -1000 < result["hardest_start_return"] < 0
    assert result["start_returns"]["min"] <= result["start_returns"]["median"] < 0


@pytest.mark.parametrize(("argv", "message"), [(["--starts", "0"], "--starts must be at least 1, got 0"),
                                               (["--angles", "2"], "--angles must be at least 8, got 2")])  # fmt: skip
def test_bad_arguments_exit_2_naming_them(argv: list[str], message: str, capsys) -> None:
    script = load_script("pendulum_optimum")
    with pytest.raises(SystemExit) as stop:
        script.main(argv)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_the_starts_of_a_runs_tests_are_the_ones_the_run_met(train_cli, tmp_path) -> None:
    """A run's test episodes start where the script says: each test's first reward is the cost of its start."""
    script = load_script("pendulum_optimum")
    run_dir = tmp_path / "run"
    args = ["task=pendulum", "algo=random", "seed=5", "train.episodes=3", "eval.episodes=2", "output.progress=false"]
    assert train_cli([*args, f"hydra.run.dir={run_dir}"]) == 0
    steps = pd.read_csv(run_dir / "steps.csv")
    firsts = steps[(steps["phase"] == "test") & (steps["t"] == 0)]
    starts = script.run_test_starts(seed=5, train_episodes=3, test_episodes=2)
    assert len(firsts) == len(starts) == 2
    for (angle, speed), (_, row) in zip(starts, firsts.iterrows(), strict=True):
        _, _, cost = script.dynamics(np.asarray(angle), np.asarray(speed), np.float32(row["action"]))
        assert row["reward"] == pytest.approx(-float(cost), abs=1e-5)
