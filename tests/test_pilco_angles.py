"""Angles observed as a cosine and a sine (``TaskModel.angles``): Deep PILCO learns the angle's change and turns the
planned state by it, so predictions stay on the unit circle; ``algo.angle_change=false`` keeps two separate dims."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from sim2real.agents.pilco.agent import make_agent
from sim2real.agents.pilco.model import angle_noise, apply_change, state_change
from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.rollout import _transition, draw_common_noise
from sim2real.agents.pilco.spec import task_for_env
from sim2real.envs.classic_control import cartpole_swingup, pendulum

FAST = {"model_iterations": 20, "policy_iterations": 2, "particles": 8, "hidden": [16, 16], "compile": "false"}
PAIR = ((1, 2),)  #: dims 1 and 2 of a 3-dim state are an angle's cosine and sine


def _on_circle(angle: torch.Tensor, other: torch.Tensor) -> torch.Tensor:
    return torch.stack([other, torch.cos(angle), torch.sin(angle)], -1)


def test_the_change_of_an_angle_is_wrapped_across_pi_and_turns_the_state_back():
    before = torch.tensor([3.1, -3.1, 0.5, -2.0])
    after = torch.tensor([-3.1, 3.0, 0.7, -2.4])
    state, next_state = _on_circle(before, torch.zeros(4)), _on_circle(after, torch.arange(4.0))
    change = state_change(state, next_state, PAIR)
    wrapped = torch.remainder(after - before + math.pi, 2 * math.pi) - math.pi
    assert torch.allclose(change[:, 1], wrapped, atol=1e-6)  # 3.1 -> -3.1 is a turn of +0.083, not -6.2
    assert change[:, 1].abs().max() < 0.5
    assert torch.equal(change[:, 2], torch.zeros(4))  # the sine's slot holds nothing
    assert torch.equal(change[:, 0], next_state[:, 0] - state[:, 0])  # other dims: the plain difference
    assert torch.allclose(apply_change(state, change, PAIR), next_state, atol=1e-6)


def test_a_turned_state_is_on_the_unit_circle_even_from_inside_it():
    state = torch.tensor([[0.0, 0.3, -0.4], [1.0, -0.05, 0.02]])  # off the circle, as a resampled particle can be
    change = torch.tensor([[0.1, 2.0, 5.0], [0.0, -1.0, -5.0]])  # the sine's slot is not read
    turned = apply_change(state, change, PAIR)
    assert torch.allclose(turned[:, 1] ** 2 + turned[:, 2] ** 2, torch.ones(2))
    expected = torch.atan2(state[:, 2], state[:, 1]) + change[:, 1]
    assert torch.allclose(
        torch.atan2(turned[:, 2], turned[:, 1]), torch.atan2(torch.sin(expected), torch.cos(expected))
    )
    assert torch.equal(turned[:, 0], state[:, 0] + change[:, 0])


def test_without_angles_the_change_is_the_plain_difference_bit_for_bit():
    state, next_state = torch.randn(5, 3), torch.randn(5, 3)
    assert torch.equal(state_change(state, next_state), next_state - state)
    assert torch.equal(apply_change(state, next_state - state), state + (next_state - state))


def test_an_angles_noise_is_placed_nowhere_or_on_its_cosine_alone():
    noise = torch.tensor([0.5, 0.08, 1e-8])
    assert torch.equal(angle_noise(noise, PAIR, "none"), torch.tensor([0.5, 0.0, 0.0]))
    assert torch.equal(angle_noise(noise, PAIR, "cosine"), torch.tensor([0.5, 0.08, 0.0]))
    assert angle_noise(noise, (), "none") is noise
    assert noise[1] == 0.08  # the model's own variances are not changed
    with pytest.raises(ValueError, match=r"algo\.angle_noise = 'circle' must be one of"):
        PilcoParams(angle_noise="circle")


def _swingup_agent(**overrides):
    env = gym.make("sim2real/CartPoleSwingUp-v0")
    agent = make_agent(PilcoParams(**{**FAST, "random_episodes": 2, **overrides}), env, seed=0, task=cartpole_swingup())
    obs, _ = env.reset(seed=0)
    for _ in range(40):  # one episode of random pushes: no learning yet (two random episodes)
        action = agent.act(obs, True)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.observe(obs, action, float(reward), next_obs, terminated, truncated)
        obs = next_obs
    assert agent.end_episode() == {"learned": 0.0}
    agent._fit_model()
    return agent, env


def test_the_swingup_model_learns_the_poles_turn_and_plans_on_the_circle():
    agent, _ = _swingup_agent()
    assert agent.angle_pairs == ((2, 3),)
    episode = agent.episodes[0]
    data = agent._training_batch()
    theta, next_theta = (np.arctan2(episode[key][:, 3], episode[key][:, 2]) for key in ("obs", "next_obs"))
    turn = np.remainder(next_theta - theta + np.pi, 2 * np.pi) - np.pi
    assert np.allclose(data.deltas[:, 2].numpy(), turn, atol=1e-5)
    assert torch.equal(data.deltas[:, 3], torch.zeros(40))
    problem = agent.rollout_problem()
    assert problem.model.angle_pairs == ((2, 3),)
    assert problem.model.noise_var[2] == problem.model.noise_var[3] == 0.0  # angle_noise: none
    assert torch.all(problem.model.noise_var[[0, 1, 4]] > 0)
    agent.params = dataclasses.replace(agent.params, angle_noise="cosine")
    on_cosine = agent.rollout_problem().model.noise_var
    assert on_cosine[2] > 0 and on_cosine[3] == 0.0
    agent.params = dataclasses.replace(agent.params, angle_noise="none")
    noise = draw_common_noise(
        torch.randn(8, 5), torch.zeros(8, 0, dtype=torch.long), model=agent.model, horizon=1, n_actions=None,
        generator=torch.Generator().manual_seed(1),
    )  # fmt: skip
    masks = [m.view(1, 8, 1, -1) for m in noise.masks]
    for population in (1, 3):  # one policy (2-D rows) and a CMA-ES population (the batched form)
        state = noise.start_states.expand(population, 8, 5).contiguous()
        actions = torch.rand(population, 8, 1, 1) * 20 - 10
        term = torch.nn.functional.linear(actions, problem.model.action_w)
        next_state, _ = _transition(
            problem.model, state, [], None if population == 1 else term, masks, box_actions=actions
        )
        radius = next_state[..., 2] ** 2 + next_state[..., 3] ** 2
        assert torch.allclose(radius, torch.ones_like(radius), atol=1e-5)


def test_angle_change_false_learns_the_cosines_and_sines_changes():
    agent, _ = _swingup_agent(angle_change=False)
    assert agent.angle_pairs == ()
    episode, data = agent.episodes[0], agent._training_batch()
    assert torch.equal(data.deltas, torch.as_tensor(episode["next_obs"] - episode["obs"]))
    assert agent.rollout_problem().model.angle_pairs == ()
    assert torch.all(agent.rollout_problem().model.noise_var > 0)


def test_angles_must_be_distinct_continuous_pairs_of_the_learned_state():
    with pytest.raises(ValueError, match=r"angles = \(\(0, 0\),\) must be distinct"):
        dataclasses.replace(pendulum(), angles=((0, 0),))
    with pytest.raises(ValueError, match="name categorical dims"):
        dataclasses.replace(pendulum(), categorical={1: 3})
    env = gym.make("Pendulum-v1")
    without_sine = task_for_env(env, pendulum(), state_dims=[0, 2])  # fine while nothing uses the angle
    with pytest.raises(ValueError, match=r"angles \(\(0, 1\),\) name dims \[1\] outside the learned state \[0, 2\]"):
        _ = without_sine.angle_pairs
    params = PilcoParams(**{**FAST, "observation_dims": [0, 2]})
    with pytest.raises(ValueError, match=r"algo\.observation_dims\): keep both dims of an angle"):
        make_agent(params, env, seed=0, task=pendulum())
    kept = make_agent(dataclasses.replace(params, angle_change=False), env, seed=0, task=pendulum())
    assert kept.angle_pairs == ()
    assert task_for_env(env, pendulum()).angle_pairs == ((0, 1),)
    assert task_for_env(env, dataclasses.replace(pendulum(), state_dims=(1, 0, 2))).angle_pairs == ((0, 1),)
