"""Deep PILCO on a user's task: start particles from visited states, and the warning when the reward is flat."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from test_pilco_api import FAST, Drift, _play, drift_task

from sim2real.agents.pilco.agent import make_agent
from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.rollout import expected_return
from sim2real.agents.pilco.signal import reward_signal
from sim2real.agents.pilco.spec import task_for_env
from sim2real.envs.task_model import TaskModel


def test_start_visited_draws_that_fraction_of_the_particles_from_visited_states():
    def far_away(n, generator):
        return torch.full((n, 1), -7.0)  # the start distribution: a point no episode visits

    env = Drift()
    agent = make_agent(PilcoParams(**FAST, start_visited=0.5), env, seed=0, task=drift_task(far_away))
    _play(env, agent, seed=0)
    _play(env, agent, seed=1)
    starts = agent.draw_noise().start_states[:, 0]
    visited = {float(x) for ep in agent.episodes for x in ep["obs"][:, 0]}
    assert (starts[:4] == -7.0).all()  # half of the 8 particles from the start distribution
    assert {float(s) for s in starts[4:]} <= visited  # the other half: states of the data, any step
    assert len({float(s) for s in starts[4:]} - {float(ep["obs"][0, 0]) for ep in agent.episodes}) > 0


@pytest.mark.parametrize(
    ("compare_starts", "compare_particles"), [("distribution", None), ("distribution", 24), ("search", None)]
)
def test_the_candidates_are_compared_where_compare_starts_says(monkeypatch, compare_starts, compare_particles):
    def far_away(n, generator):
        return torch.full((n, 1), -7.0)  # the start distribution: a point no episode visits

    env = Drift()
    params = PilcoParams(
        **FAST, start_visited=0.5, policy_restarts=1, compare_starts=compare_starts, compare_particles=compare_particles
    )
    agent = make_agent(params, env, seed=0, task=drift_task(far_away))
    _play(env, agent, seed=0)
    compared = []

    def recording(problem, policy, noise, **kwargs):
        compared.append(noise.start_states[:, 0].clone())
        return expected_return(problem, policy, noise, **kwargs)

    monkeypatch.setattr("sim2real.agents.pilco.agent.expected_return", recording)
    _play(env, agent, seed=1)  # a search of two runs (and the incumbent): one comparison
    assert len(compared) == 1 and compared[0].shape == (compare_particles or FAST["particles"],)
    from_distribution = int((compared[0] == -7.0).sum())
    if compare_starts == "distribution":
        assert from_distribution == len(compared[0])  # every particle from the start distribution
    else:
        assert from_distribution == FAST["particles"] // 2  # the search's own mix: half visited states
    assert not (agent.draw_noise().start_states[:, 0] == -7.0).all()  # the search itself still starts half visited


def test_compare_particles_must_be_positive_and_compare_starts_a_choice():
    with pytest.raises(ValueError, match=r"algo\.compare_particles"):
        PilcoParams(compare_particles=0)
    with pytest.raises(ValueError, match=r"algo\.compare_starts"):
        PilcoParams(compare_starts="visited")


def test_start_visited_must_be_a_fraction():
    with pytest.raises(ValueError, match=r"algo\.start_visited"):
        PilcoParams(start_visited=1.5)


def mountain_car_like(bonus_edge: float) -> TaskModel:
    """Drift with a goal bonus at x >= 9 (smoothed) and an action cost: the reward MountainCar has."""

    def reward(state, action, next_state, class_probs):
        return 100.0 * torch.sigmoid((next_state[..., 0] - 9.0) / bonus_edge) - 0.1 * action[..., 0] ** 2

    return TaskModel(reward=reward, episode_length=5, name="goal")


def test_a_goal_no_episode_came_near_is_reported(caplog):
    env = Drift()  # starts in [2, 3], moves at most 1 per step: x never gets near 9 in 5 steps
    agent = make_agent(PilcoParams(**FAST, random_episodes=1), env, seed=0, task=mountain_car_like(0.05))
    with caplog.at_level(logging.WARNING, logger="sim2real.agents.pilco"):
        _play(env, agent, seed=0)
        _play(env, agent, seed=1)
    warnings = [r.getMessage() for r in caplog.records if "nothing to go on but the action" in r.getMessage()]
    assert len(warnings) == 1  # once per agent, not every episode
    assert "shape the reward" in warnings[0] and "algo.horizon" in warnings[0]
    info = agent.end_episode()  # (no new data: the diagnostics are still reported)
    assert info["reward_state_spread"] < 0.01 * info["reward_action_spread"]


def test_a_reward_that_varies_with_the_state_is_not_reported(caplog):
    env = Drift()
    agent = make_agent(PilcoParams(**FAST, random_episodes=1), env, seed=0, task=drift_task())
    with caplog.at_level(logging.WARNING, logger="sim2real.agents.pilco"):
        _play(env, agent, seed=0)
    assert not [r for r in caplog.records if "nothing to go on" in r.getMessage()]


def test_reward_signal_reads_discrete_actions_as_one_hot_rows():
    seen = {}

    def reward(state, action, next_state, class_probs):
        seen["action"] = action
        return action[..., 1]  # 1 for action 1, else 0: only the action moves it

    class Pushes(Drift):
        import gymnasium as gym

        action_space = gym.spaces.Discrete(3)

    task = task_for_env(Pushes(), TaskModel(reward=reward, episode_length=5))
    obs = np.zeros((4, 1), np.float32)
    signal = reward_signal(task, obs, np.array([0, 1, 2, 1]), obs + 1, n_actions=3)
    assert seen["action"].shape == (4, 3) and seen["action"].sum(-1).eq(1).all()
    assert signal.action == 1.0 and signal.state == 0.0 and signal.flat
