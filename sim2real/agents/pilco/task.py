"""What Deep PILCO needs to know about an environment: state dims, categorical dims, reward, horizon."""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch

from sim2real.agents.pilco.rollout import RewardFn


@dataclass
class PilcoTask:
    """A Gymnasium task as Deep PILCO sees it.

    Attributes:
        observation_space: a Box.
        action_space: Discrete or Box.
        reward_fn: differentiable expected reward of a predicted next state, see
            :data:`sim2real.agents.pilco.rollout.RewardFn` (continuous parts in observation units, categorical parts
            as class probabilities, in the order of ``categorical``).
        horizon: rollout length (steps per episode).
        state_dims: observation indices that form the learned state (default: all).
        categorical: observation index -> number of classes, for integer-valued dims (values 0 .. C-1) predicted
            by a categorical head; every other state dim is continuous (its change is predicted, Gaussian).
        start_observation: the nominal reset observation (only used to rebuild transitions from steps.csv).
        class_prior: per categorical dim, the class distribution assumed away from the data (default uniform),
            see :class:`sim2real.agents.pilco.rollout.NoveltyPrior`.
        optimistic_prior: the class prior of the first learning episode (default: ``class_prior``); the agent
            moves it linearly to ``class_prior`` over ``novelty_decay_episodes`` learning episodes.
    """

    observation_space: gym.spaces.Box
    action_space: gym.spaces.Space
    reward_fn: RewardFn
    horizon: int
    state_dims: list[int] | None = None
    categorical: dict[int, int] = field(default_factory=dict)
    start_observation: np.ndarray | None = None
    class_prior: list[np.ndarray] | None = None
    optimistic_prior: list[np.ndarray] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.observation_space, gym.spaces.Box) or len(self.observation_space.shape) != 1:
            raise ValueError(f"Deep PILCO needs a 1-D Box observation space, got {self.observation_space}")
        if not isinstance(self.action_space, gym.spaces.Discrete | gym.spaces.Box):
            raise ValueError(f"Deep PILCO needs a Discrete or Box action space, got {self.action_space}")
        n_obs = self.observation_space.shape[0]
        dims = list(range(n_obs)) if self.state_dims is None else [int(d) for d in self.state_dims]
        bad = [d for d in [*dims, *self.categorical] if not 0 <= d < n_obs]
        if bad or any(d not in dims for d in self.categorical):
            raise ValueError(f"state dims {dims} / categorical {self.categorical} outside the {n_obs} observation dims")
        self.state_dims = dims
        if not self.continuous_dims:
            raise ValueError("Deep PILCO needs at least one continuous state dimension")
        if self.class_prior is None:
            self.class_prior = [np.full(c, 1.0 / c) for c in self.classes]
        if self.optimistic_prior is None:
            self.optimistic_prior = [np.array(q) for q in self.class_prior]
        for name in ("class_prior", "optimistic_prior"):
            sizes = [len(q) for q in getattr(self, name)]
            if sizes != self.classes:
                raise ValueError(f"{name} sizes {sizes} != classes {self.classes}")

    @property
    def continuous_dims(self) -> list[int]:
        return [d for d in self.state_dims or [] if d not in self.categorical]

    @property
    def categorical_dims(self) -> list[int]:
        return [d for d in self.state_dims or [] if d in self.categorical]

    @property
    def classes(self) -> list[int]:
        return [self.categorical[d] for d in self.categorical_dims]

    @property
    def discrete(self) -> bool:
        return isinstance(self.action_space, gym.spaces.Discrete)

    def split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observations (..., D) -> continuous part (..., Dc) float32 and classes (..., n_categorical) int64."""
        obs = np.asarray(obs, dtype=np.float32)
        cont = obs[..., self.continuous_dims]
        classes = np.rint(obs[..., self.categorical_dims]).astype(np.int64)
        return cont, np.clip(classes, 0, np.array(self.classes, dtype=np.int64) - 1)


def arena_task(
    env: gym.Env, state_dims: list[int] | None = None, optimism: float = 0.0, start_optimism: float | None = None
) -> PilcoTask:
    """The task of :class:`sim2real.envs.arena_env.ArenaEnv`: reward = P(N_E = target) of the next state.

    ``optimism`` in [0, 1] moves the N_E prior away from the data from uniform towards N_E = target;
    ``start_optimism`` (default ``optimism``) is the same for the first learning episode.

    Default state: estimated x, y (continuous) and N_E (categorical, 0 .. detection_slots); the enemy slots are
    left out (the enemies never move, so they are a function of the position).
    """
    base = env.unwrapped
    n_obs = base.observation_space.shape[0]
    count_dim = n_obs - 1
    dims = [0, 1, count_dim] if state_dims is None else list(state_dims)
    categorical = {count_dim: int(base.slots) + 1} if count_dim in dims else {}
    target = int(base.target)
    if not categorical:
        raise ValueError(f"algo.observation_dims = {dims} must include N_E (index {count_dim}), the reward's input")

    def reward_fn(next_state: torch.Tensor, class_probs: list[torch.Tensor]) -> torch.Tensor:
        return class_probs[0][..., target]

    start = np.full(n_obs, -1.0, dtype=np.float32)
    start[:2] = base.world.case.start
    start[count_dim] = 0.0  # N_E at the reset is not in steps.csv; the paper's start zones see no enemy
    n_classes = categorical[count_dim]

    def prior(weight: float) -> np.ndarray:
        q = np.full(n_classes, (1.0 - weight) / n_classes)
        q[target] += weight
        return q

    return PilcoTask(
        base.observation_space,
        base.action_space,
        reward_fn,
        int(base.episode_length),
        dims,
        categorical,
        start,
        [prior(optimism)],
        [prior(optimism if start_optimism is None else start_optimism)],
    )


def is_arena_env(env: gym.Env) -> bool:
    base = env.unwrapped
    return all(hasattr(base, name) for name in ("world", "target", "slots", "episode_length"))
