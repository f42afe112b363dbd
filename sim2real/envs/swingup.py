"""Cart-pole swing-up, the benchmark of PILCO (Deisenroth & Rasmussen 2011) and Deep PILCO (Gal et al. 2016).

``gym.make("sim2real/CartPoleSwingUp-v0")``: the pole starts hanging down and must be swung up and balanced above
the cart by pushing the cart. The physics and the cost are those of PILCO's cart-pole scenario: a cart of 0.5 kg
on a frictional track (0.1 N s/m) with a uniform pole of 0.5 kg and 0.5 m, g = 9.82 m/s^2, a force in [-10, 10] N
held for 0.1 s per step, 40 steps (4 s) per episode, and the saturating reward exp(-d^2 / (2 * 0.25^2)) of the
distance d (m) from the pole's tip to its upright position above the track's centre (1 upright at the centre,
about 3e-4 hanging down). The start is N((0, 0, pi, 0), 0.1^2 I) in (x, x_dot, theta, theta_dot).

Frames and units: x (m) along the track, positive to the right; theta (rad) the pole's angle from upright,
positive when its tip leans right (the tip is at (x + l sin theta, l cos theta)); velocities in m/s and rad/s.
The observation is (x, x_dot, cos theta, sin theta, theta_dot) as float32; the action is the force (N).

The episode counts as **solved** when the pole's tip stays within :data:`UPRIGHT_TIP_DISTANCE` (0.2 m) of the
upright target at every step of the last :data:`SOLVED_LAST_STEPS` steps (1 s): :func:`solved` decides it from the
episode's rewards (steps.csv's ``reward`` column), since the reward is a function of that distance only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

#: cart and pole masses (kg), pole length (m), track friction (N s/m), gravity (m/s^2): PILCO's cart-pole
CART_MASS = 0.5
POLE_MASS = 0.5
POLE_LENGTH = 0.5
FRICTION = 0.1
GRAVITY = 9.82
#: largest force on the cart (N), control period (s), integration substeps per step, steps per episode
MAX_FORCE = 10.0
STEP_S = 0.1
SUBSTEPS = 10
EPISODE_STEPS = 40
#: width of the saturating reward (m) and the start's standard deviation in every state dim
REWARD_WIDTH = 0.25
START_STD = 0.1
#: the episode is solved when the tip stays within this distance (m) of upright over the last steps
UPRIGHT_TIP_DISTANCE = 0.2
SOLVED_LAST_STEPS = 10
#: the reward at that distance: a step is upright when its reward is at least this
UPRIGHT_REWARD = math.exp(-0.5 * (UPRIGHT_TIP_DISTANCE / REWARD_WIDTH) ** 2)


def derivatives(state: np.ndarray, force: float) -> np.ndarray:
    """d/dt of (x, x_dot, theta, theta_dot) under ``force`` (N): the cart-pole's equations of motion
    (Lagrangian of a cart with track friction and a uniform pole, theta = 0 upright)."""
    _, x_dot, theta, theta_dot = state
    sin, cos = math.sin(theta), math.cos(theta)
    m, total, length = POLE_MASS, CART_MASS + POLE_MASS, POLE_LENGTH
    push = force - FRICTION * x_dot
    denominator = 4.0 * total - 3.0 * m * cos**2
    x_acc = (4.0 * push - 3.0 * m * GRAVITY * sin * cos + 2.0 * m * length * theta_dot**2 * sin) / denominator
    theta_acc = (6.0 * total * GRAVITY * sin - 6.0 * push * cos - 3.0 * m * length * theta_dot**2 * sin * cos) / (
        length * denominator
    )
    return np.array([x_dot, x_acc, theta_dot, theta_acc])


def tip_distance(x: float, theta: float) -> float:
    """Distance (m) from the pole's tip to its upright position above the track's centre."""
    return math.hypot(x + POLE_LENGTH * math.sin(theta), POLE_LENGTH * math.cos(theta) - POLE_LENGTH)


def solved(rewards: Sequence[float]) -> bool:
    """Whether an episode with these per-step rewards kept the pole upright (tip within 0.2 m) over its last
    :data:`SOLVED_LAST_STEPS` steps."""
    tail = list(rewards)[-SOLVED_LAST_STEPS:]
    return len(tail) == SOLVED_LAST_STEPS and min(tail) >= UPRIGHT_REWARD


class CartPoleSwingUpEnv(gym.Env):
    """The cart-pole swing-up (module docstring): Box(5) observation, Box(1) force, no termination (the time
    limit of :data:`EPISODE_STEPS` steps comes from the registration's ``max_episode_steps``)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}  # type: ignore[misc]  # gym.Env: an instance field

    def __init__(self) -> None:
        high = np.array([np.inf, np.inf, 1.0, 1.0, np.inf], dtype=np.float32)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-MAX_FORCE, MAX_FORCE, shape=(1,), dtype=np.float32)
        self.state = np.zeros(4)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.state = np.array([0.0, 0.0, math.pi, 0.0]) + self.np_random.normal(0.0, START_STD, size=4)
        return self._observation(), {}

    def step(self, action: Any):
        force = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -MAX_FORCE, MAX_FORCE))
        h, s = STEP_S / SUBSTEPS, self.state
        for _ in range(SUBSTEPS):  # classical Runge-Kutta, the force held over the step
            k1 = derivatives(s, force)
            k2 = derivatives(s + 0.5 * h * k1, force)
            k3 = derivatives(s + 0.5 * h * k2, force)
            k4 = derivatives(s + h * k3, force)
            s = s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.state = s
        distance = tip_distance(s[0], s[2])
        reward = math.exp(-0.5 * (distance / REWARD_WIDTH) ** 2)
        return self._observation(), reward, False, False, {"tip_distance": distance}

    def _observation(self) -> np.ndarray:
        x, x_dot, theta, theta_dot = self.state
        return np.array([x, x_dot, math.cos(theta), math.sin(theta), theta_dot], dtype=np.float32)
