"""The cart-pole swing-up (``sim2real/CartPoleSwingUp-v0``) and its model task."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import sim2real  # noqa: F401  (registers the env)
from sim2real.envs import SWINGUP_ENV_ID, swingup
from sim2real.envs.classic_control import cartpole_swingup


def pole_energy(state: np.ndarray) -> float:
    """Total mechanical energy (J) of the cart and the pole, zero height at the pivot."""
    _, x_dot, theta, theta_dot = state
    m, total, length = swingup.POLE_MASS, swingup.CART_MASS + swingup.POLE_MASS, swingup.POLE_LENGTH
    kinetic = 0.5 * total * x_dot**2 + 0.5 * m * length * math.cos(theta) * x_dot * theta_dot
    kinetic += m * length**2 * theta_dot**2 / 6.0
    return kinetic + m * swingup.GRAVITY * 0.5 * length * math.cos(theta)


def test_the_env_passes_gymnasiums_checker_and_starts_hanging_down():
    env = gym.make(SWINGUP_ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert starts[:, 2].mean() == pytest.approx(-1.0, abs=0.01)  # cos(pi): hanging down
    assert starts[:, 0].std() == pytest.approx(swingup.START_STD, rel=0.2)
    steps = 0
    env.reset(seed=0)
    while True:
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        assert 0.0 <= reward <= 1.0 and not terminated
        if truncated:
            break
    assert steps == swingup.EPISODE_STEPS


def test_without_friction_or_force_the_energy_is_kept(monkeypatch):
    monkeypatch.setattr(swingup, "FRICTION", 0.0)
    env = swingup.CartPoleSwingUpEnv()
    env.reset(seed=0)
    env.state = np.array([0.0, 0.3, 0.4, -1.0])
    before = pole_energy(env.state)
    for _ in range(40):
        env.step(np.zeros(1, dtype=np.float32))
    assert pole_energy(env.state) == pytest.approx(before, abs=1e-4)


def test_a_push_to_the_right_tips_an_upright_pole_to_the_left():
    env = swingup.CartPoleSwingUpEnv()
    env.reset(seed=0)
    env.state = np.zeros(4)
    obs, reward, *_ = env.step(np.array([swingup.MAX_FORCE], dtype=np.float32))
    assert obs[1] > 0 and obs[3] < 0  # the cart moves right, sin(theta) < 0: the tip leans left
    assert reward < 1.0


def test_the_model_reward_is_the_envs_reward_of_the_next_state():
    env = swingup.CartPoleSwingUpEnv()
    obs, _ = env.reset(seed=3)
    task = cartpole_swingup()
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-10, 10, size=1).astype(np.float32)
        next_obs, reward, *_ = env.step(action)
        model = task.reward(torch.as_tensor(obs), torch.as_tensor(action), torch.as_tensor(next_obs), [])
        assert float(model) == pytest.approx(reward, abs=1e-5)
        obs = next_obs


def test_the_model_start_sampler_draws_the_envs_reset_distribution():
    task = cartpole_swingup()
    sampled = task.start(4000, torch.Generator().manual_seed(0)).numpy()
    env = swingup.CartPoleSwingUpEnv()
    reset = np.array([env.reset(seed=s)[0] for s in range(4000)])
    np.testing.assert_allclose(sampled.mean(0), reset.mean(0), atol=0.01)
    np.testing.assert_allclose(sampled.std(0), reset.std(0), atol=0.01)


def test_solved_means_upright_over_the_last_second():
    up, down = 1.0, 0.0
    assert swingup.solved([down] * 30 + [up] * 10)
    assert not swingup.solved([down] * 31 + [up] * 9)
    assert not swingup.solved([up] * 39 + [down])
    assert not swingup.solved([up] * 5)  # shorter than the last second
    edge = swingup.UPRIGHT_REWARD  # the reward with the tip 0.2 m from upright
    assert swingup.solved([edge] * 10) and not swingup.solved([edge - 1e-9] * 10)
    assert math.exp(-0.5 * (swingup.tip_distance(0.2, 0.0) / swingup.REWARD_WIDTH) ** 2) == pytest.approx(edge)
