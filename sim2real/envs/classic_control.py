"""Model tasks of classic-control envs: what a model-based learner needs besides the spaces.

Each function takes no arguments and returns the :class:`~sim2real.envs.task_model.TaskModel` of one registered
env (a task config names it as ``model: "sim2real.envs.classic_control:pendulum"``). The rewards, terminations
and start distributions of Pendulum and CartPole are those of Gymnasium 1.x (``gymnasium/envs/classic_control/``),
the cart-pole swing-up's those of :mod:`sim2real.envs.swingup`, written in torch.
"""

from __future__ import annotations

import math

import torch

from sim2real.envs import swingup
from sim2real.envs.task_model import TaskModel

#: Pendulum-v1: torque limit (N m) and time limit (steps of 0.05 s)
PENDULUM_MAX_TORQUE = 2.0
PENDULUM_STEPS = 200
#: CartPole-v1: the episode ends when |x| > 2.4 m or |theta| > 12 degrees; time limit in steps of 0.02 s
CARTPOLE_X_LIMIT = 2.4
CARTPOLE_THETA_LIMIT = 12 * 2 * math.pi / 360
CARTPOLE_STEPS = 500
#: width of the smooth edge of CartPole's termination, in metres and radians (the env's edge is a step)
CARTPOLE_EDGE_X = 0.05
CARTPOLE_EDGE_THETA = 0.005


def pendulum() -> TaskModel:
    """Pendulum-v1 (swing-up): the env's own reward, r = -(theta^2 + 0.1 theta_dot^2 + 0.001 u^2).

    Observation (cos theta, sin theta, theta_dot) with theta in radians (0 = upright) and theta_dot in rad/s; action
    u, the torque in [-2, 2] N m. The reward is of the state *before* the step (as the env computes it), with
    theta = atan2(sin, cos) in [-pi, pi]. Starts: theta ~ U[-pi, pi], theta_dot ~ U[-1, 1] (the env's reset).
    Angles: theta, as observation dims (0, 1).
    """

    def reward(
        state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor, class_probs: list[torch.Tensor]
    ) -> torch.Tensor:
        theta = torch.atan2(state[..., 1], state[..., 0])
        torque = action[..., 0].clamp(-PENDULUM_MAX_TORQUE, PENDULUM_MAX_TORQUE)
        return -(theta**2 + 0.1 * state[..., 2] ** 2 + 0.001 * torque**2)

    def sample_start(n: int, generator: torch.Generator) -> torch.Tensor:
        theta = (torch.rand(n, generator=generator) * 2.0 - 1.0) * math.pi
        theta_dot = torch.rand(n, generator=generator) * 2.0 - 1.0
        return torch.stack([torch.cos(theta), torch.sin(theta), theta_dot], dim=-1)

    return TaskModel(
        reward=reward, episode_length=PENDULUM_STEPS, start=sample_start, angles=((0, 1),), name="Pendulum-v1"
    )


def cartpole() -> TaskModel:
    """CartPole-v1 (balancing): the env pays 1 per step until the episode ends.

    Observation (x, x_dot, theta, theta_dot): cart position (m) and velocity (m/s), pole angle (rad, 0 = upright) and
    angular velocity (rad/s); actions 0 (push left) and 1 (push right). The termination |x| > 2.4 or |theta| >
    12 degrees is made smooth (a logistic edge of 5 cm and 0.005 rad). The reward is the env's 1 per step less a
    quadratic penalty, 0.5 (theta / 12 deg)^2 + 0.5 (x / 2.4 m)^2, that is 0 upright in the centre: a smooth
    stand-in with a gradient long before the pole falls (with the reward 1 alone the planner sees one only near
    the edge). Starts: every dim ~ U[-0.05, 0.05] (the env's reset).
    """

    def reward(
        state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor, class_probs: list[torch.Tensor]
    ) -> torch.Tensor:
        theta = next_state[..., 2] / CARTPOLE_THETA_LIMIT
        x = next_state[..., 0] / CARTPOLE_X_LIMIT
        return 1.0 - 0.5 * theta**2 - 0.5 * x**2

    def termination(
        state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor, class_probs: list[torch.Tensor]
    ) -> torch.Tensor:
        inside_x = torch.sigmoid((CARTPOLE_X_LIMIT - next_state[..., 0].abs()) / CARTPOLE_EDGE_X)
        inside_theta = torch.sigmoid((CARTPOLE_THETA_LIMIT - next_state[..., 2].abs()) / CARTPOLE_EDGE_THETA)
        return 1.0 - inside_x * inside_theta

    def sample_start(n: int, generator: torch.Generator) -> torch.Tensor:
        return (torch.rand((n, 4), generator=generator) * 2.0 - 1.0) * 0.05

    return TaskModel(
        reward=reward, episode_length=CARTPOLE_STEPS, termination=termination, start=sample_start, name="CartPole-v1"
    )


#: the swing-up's state scaling (x m, x_dot m/s, cos, sin, theta_dot rad/s): about the range a swing-up covers
SWINGUP_SCALE = ((-2.0, -4.0, -1.0, -1.0, -12.0), (2.0, 4.0, 1.0, 1.0, 12.0))


def cartpole_swingup() -> TaskModel:
    """Cart-pole swing-up (:mod:`sim2real.envs.swingup`): the env's saturating reward of the next state,
    r = exp(-d^2 / (2 * 0.25^2)) with d (m) the distance from the pole's tip to its upright position.

    Observation (x, x_dot, cos theta, sin theta, theta_dot): cart position (m) and velocity (m/s), the pole's angle
    from upright as its cosine and sine, its angular velocity (rad/s); action: the force (N) in [-10, 10]. No
    termination. Starts: (x, x_dot, theta, theta_dot) ~ N((0, 0, pi, 0), 0.1^2 I), hanging down (the env's reset).
    Angles: theta, as observation dims (2, 3).
    """
    length = swingup.POLE_LENGTH

    def reward(
        state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor, class_probs: list[torch.Tensor]
    ) -> torch.Tensor:
        tip_x = next_state[..., 0] + length * next_state[..., 3]
        tip_y = length * next_state[..., 2] - length
        return torch.exp(-0.5 * (tip_x**2 + tip_y**2) / swingup.REWARD_WIDTH**2)

    def sample_start(n: int, generator: torch.Generator) -> torch.Tensor:
        noise = torch.randn((n, 4), generator=generator) * swingup.START_STD
        x, x_dot, theta_dot = noise[:, 0], noise[:, 1], noise[:, 3]
        theta = math.pi + noise[:, 2]
        return torch.stack([x, x_dot, torch.cos(theta), torch.sin(theta), theta_dot], dim=-1)

    return TaskModel(
        reward=reward,
        episode_length=swingup.EPISODE_STEPS,
        start=sample_start,
        state_scale=SWINGUP_SCALE,
        angles=((2, 3),),
        name="CartPoleSwingUp",
    )
