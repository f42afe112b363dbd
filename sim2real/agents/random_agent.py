"""Uniformly random moves (``algo=random``): the floor every learner must beat."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from sim2real.core.checks import at_least, require


@dataclass
class RandomParams:
    """``conf/algo/random.yaml``: no settings besides the name."""

    name: str = "random"  #: the algorithm; the CSV ``algo`` column
    #: default of ``train.episodes`` for this algorithm (as many as DQL)
    train_episodes: int = 400

    def __post_init__(self) -> None:
        require(self.name == "random", f"algo.name = {self.name!r} must be 'random' for these parameters")
        at_least("algo.train_episodes", self.train_episodes, 1)


class RandomAgent:
    """Picks every action uniformly from its own generator (a Discrete index, or a point of a bounded Box);
    learns nothing."""

    def __init__(self, action_space: gym.spaces.Discrete | gym.spaces.Box, seed: int) -> None:
        if isinstance(action_space, gym.spaces.Box) and not action_space.is_bounded():
            raise ValueError(f"algo=random needs a bounded Box action space, got {action_space}")
        if not isinstance(action_space, gym.spaces.Discrete | gym.spaces.Box):
            raise ValueError(f"algo=random needs a Discrete or Box action space, got {action_space}")
        self.action_space = action_space
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, explore: bool) -> int | np.ndarray:
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            return int(space.start + self.rng.integers(space.n))
        return self.rng.uniform(space.low, space.high).astype(space.dtype)

    def observe(
        self,
        obs: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Nothing to learn."""

    def end_episode(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]


def make_agent(params: RandomParams, env: gym.Env, seed: int, *, task: Any = None) -> RandomAgent:
    """A random agent over ``env``'s action space (Discrete or bounded Box)."""
    space = env.action_space
    if not isinstance(space, gym.spaces.Discrete | gym.spaces.Box):
        raise ValueError(f"algo=random needs a Discrete or Box action space, got {space}")
    return RandomAgent(space, seed)
