"""The runner's episode loop on plain Gymnasium envs: Box actions, steps.csv fields from ``info`` only."""

import gymnasium as gym
import numpy as np
import pytest

from sim2real.agents.random_agent import RandomAgent
from sim2real.experiment.runformat.columns import action_cell, step_row
from sim2real.experiment.runner.episode import env_action, run_episode


def test_action_cell_writes_indices_numbers_and_lists():
    assert action_cell(3) == 3 and isinstance(action_cell(np.int64(2)), int)
    assert action_cell(np.array([0.25], dtype=np.float32)) == pytest.approx(0.25)
    assert action_cell(np.array([0.5, -1.0])) == "[0.5, -1.0]"


def test_env_action_matches_the_space():
    env = gym.make("Pendulum-v1")
    action = env_action(env, [1.5])
    assert action.dtype == env.action_space.dtype and action.shape == env.action_space.shape
    assert env_action(gym.make("CartPole-v1"), np.int64(1)) == 1


def test_step_row_leaves_arena_fields_empty_without_them_in_info():
    row = step_row(0, np.array([0.1]), -3.0, {})
    assert np.isnan(row["est_x"]) and np.isnan(row["true_y"]) and row["detected"] is None
    assert row["true_visible"] == -1 and row["reached"] and row["exec_s"] == 0.0


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_run_episode_on_gymnasium_envs(env_id):
    env = gym.make(env_id, max_episode_steps=20)
    agent = RandomAgent(env.action_space, seed=0)
    rows: list[dict] = []
    result = run_episode(env, agent, learn=True, seed=0, on_step=rows.append)
    assert 1 <= result.n_iterations == len(rows) <= 20
    assert result.reward == pytest.approx(sum(row["reward"] for row in rows))
    again: list[dict] = []
    run_episode(env, RandomAgent(env.action_space, seed=0), learn=True, seed=0, on_step=again.append)
    assert [row["action"] for row in rows] == [row["action"] for row in again]  # deterministic per seed


def test_random_agent_refuses_unbounded_boxes():
    with pytest.raises(ValueError, match="bounded Box"):
        RandomAgent(gym.spaces.Box(-np.inf, np.inf, (1,)), seed=0)
