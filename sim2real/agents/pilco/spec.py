"""A task as Deep PILCO sees it: the env's spaces, the :class:`~sim2real.envs.task_model.TaskModel`, class priors."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np

from sim2real.envs.arena_env import ArenaEnv
from sim2real.envs.task_model import AnglePairs, StartSampler, TaskModel, arena_task_model


@dataclass
class PilcoSpec:
    """The spaces and the task model of one environment, with the index bookkeeping Deep PILCO needs.

    Attributes:
        observation_space: a 1-D Box.
        action_space: Discrete or Box.
        model: the reward, termination, categorical dims, state dims, start distribution and episode length.
        state_dims: observation indices of the learned state (default: ``model.state_dims``, else all).
        class_prior: per categorical dim, the class distribution assumed away from the data (default uniform),
            see :class:`sim2real.agents.pilco.novelty.NoveltyPrior`.
        optimistic_prior: the class prior of the first learning episode (default: ``class_prior``); the agent
            moves it linearly to ``class_prior`` over ``novelty_decay_episodes`` learning episodes.
        start_observation: the nominal reset observation (only used to rebuild transitions from steps.csv).
    """

    observation_space: gym.spaces.Box
    action_space: gym.spaces.Discrete | gym.spaces.Box
    model: TaskModel
    state_dims: list[int] | None = None
    class_prior: list[np.ndarray] | None = None
    optimistic_prior: list[np.ndarray] | None = None
    start_observation: np.ndarray | None = None
    categorical: dict[int, int] = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.observation_space, gym.spaces.Box) or len(self.observation_space.shape) != 1:
            raise ValueError(f"Deep PILCO needs a 1-D Box observation space, got {self.observation_space}")
        if not isinstance(self.action_space, gym.spaces.Discrete | gym.spaces.Box):
            raise ValueError(f"Deep PILCO needs a Discrete or Box action space, got {self.action_space}")
        if isinstance(self.action_space, gym.spaces.Box) and not (
            np.all(np.isfinite(self.action_space.low)) and np.all(np.isfinite(self.action_space.high))
        ):
            raise ValueError(f"Deep PILCO needs a bounded Box action space, got {self.action_space}")
        n_obs = self.observation_space.shape[0]
        self.categorical = {int(d): int(c) for d, c in self.model.categorical.items()}
        chosen = self.state_dims if self.state_dims is not None else self.model.state_dims
        dims = list(range(n_obs)) if chosen is None else [int(d) for d in chosen]
        bad = [d for d in [*dims, *self.categorical] if not 0 <= d < n_obs]
        if bad or any(d not in dims for d in self.categorical):
            raise ValueError(f"state dims {dims} / categorical {self.categorical} outside the {n_obs} observation dims")
        self.state_dims = sorted(dims)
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
    def angle_pairs(self) -> AnglePairs:
        """The task's angles as (cos, sin) positions among the continuous dims (the model's and rollouts' index).

        Raises:
            ValueError: an angle's cosine or sine is not a learned continuous dim (``algo.observation_dims``).
        """
        position = {d: i for i, d in enumerate(self.continuous_dims)}
        outside = [i for pair in self.model.angles for i in pair if i not in position]
        if outside:
            raise ValueError(
                f"the task's angles {self.model.angles} name dims {outside} outside the learned state "
                f"{self.state_dims} (algo.observation_dims): keep both dims of an angle, or set algo.angle_change=false"
            )
        return tuple((position[c], position[s]) for c, s in self.model.angles)

    @property
    def classes(self) -> list[int]:
        return [self.categorical[d] for d in self.categorical_dims]

    @property
    def discrete(self) -> bool:
        return isinstance(self.action_space, gym.spaces.Discrete)

    @property
    def episode_length(self) -> int:
        return self.model.episode_length

    def start_sampler(self, choice: str | None) -> StartSampler | None:
        """The task's own start sampler when the start distribution is ``task`` (``choice`` None = the task's)."""
        start = self.model.start
        if choice in (None, "task") and callable(start):
            return start
        if choice == "task":
            raise ValueError(f"algo.start_distribution = task, but the task {self.model.name!r} supplies no sampler")
        return None

    def start_kind(self, choice: str | None) -> str:
        """``observed``, ``gaussian`` or ``task``: ``choice`` (algo.start_distribution) or the task's own."""
        if choice is not None:
            self.start_sampler(choice)  # raises when the task has no sampler
            return choice
        return "task" if callable(self.model.start) else str(self.model.start)

    def split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observations (..., D) -> continuous part (..., Dc) float32 and classes (..., n_categorical) int64."""
        obs = np.asarray(obs, dtype=np.float32)
        cont = obs[..., self.continuous_dims]
        classes = np.rint(obs[..., self.categorical_dims]).astype(np.int64)
        return cont, np.clip(classes, 0, np.array(self.classes, dtype=np.int64) - 1)

    def scale_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(low, high) of the continuous dims for the state scaler: the task's, else finite space bounds, else None."""
        if self.model.state_scale is not None:
            low, high = (np.asarray(v, dtype=np.float32) for v in self.model.state_scale)
            if low.shape != (len(self.continuous_dims),) or high.shape != low.shape or not np.all(high > low):
                raise ValueError(f"TaskModel.state_scale {self.model.state_scale} must be (low, high) with Dc each")
            return low, high
        space = self.observation_space
        low_b, high_b = space.low[self.continuous_dims], space.high[self.continuous_dims]
        return (low_b, high_b) if np.all(np.isfinite(low_b)) and np.all(np.isfinite(high_b)) else None


def task_for_env(env: gym.Env, model: TaskModel, state_dims: list[int] | None = None) -> PilcoSpec:
    """Deep PILCO's view of ``env`` with the task model ``model`` (``state_dims``: algo.observation_dims)."""
    observation_space, action_space = _spaces(env)
    return PilcoSpec(observation_space, action_space, model, state_dims)


def _spaces(env: gym.Env) -> tuple[gym.spaces.Box, gym.spaces.Discrete | gym.spaces.Box]:
    """``env``'s observation and action spaces, checked to be the kinds Deep PILCO takes."""
    base = env.unwrapped
    observation_space, action_space = base.observation_space, base.action_space
    if not isinstance(observation_space, gym.spaces.Box):
        raise ValueError(f"Deep PILCO needs a 1-D Box observation space, got {observation_space}")
    if not isinstance(action_space, gym.spaces.Discrete | gym.spaces.Box):
        raise ValueError(f"Deep PILCO needs a Discrete or Box action space, got {action_space}")
    return observation_space, action_space


def arena_task(
    env: gym.Env, state_dims: list[int] | None = None, optimism: float = 0.0, start_optimism: float | None = None
) -> PilcoSpec:
    """The task of :class:`sim2real.envs.arena_env.ArenaEnv` (:func:`~sim2real.envs.task_model.arena_task_model`).

    ``optimism`` in [0, 1] moves the N_E prior away from the data from uniform towards N_E = target;
    ``start_optimism`` (default ``optimism``) is the same for the first learning episode.
    """
    base = env.unwrapped
    if not isinstance(base, ArenaEnv):
        raise TypeError(f"arena_task needs an ArenaEnv, got {type(base).__name__}")
    observation_space, action_space = _spaces(base)
    model = arena_task_model(base)
    count_dim = observation_space.shape[0] - 1
    dims = list(model.state_dims or []) if state_dims is None else list(state_dims)
    if count_dim not in dims:
        raise ValueError(f"algo.observation_dims = {dims} must include N_E (index {count_dim}), the reward's input")
    if not {0, 1} <= set(dims):  # the map's lookup reads x and y
        model = replace(model, feasible=None)
    target, n_classes = int(base.target), model.categorical[count_dim]

    def prior(weight: float) -> np.ndarray:
        q = np.full(n_classes, (1.0 - weight) / n_classes)
        q[target] += weight
        return q

    start = np.full(observation_space.shape[0], -1.0, dtype=np.float32)
    start[:2] = base.world.case.start
    start[count_dim] = 0.0  # N_E at the reset is not in steps.csv; the paper's start zones see no enemy
    return PilcoSpec(
        observation_space,
        action_space,
        model,
        dims,
        [prior(optimism)],
        [prior(optimism if start_optimism is None else start_optimism)],
        start,
    )


def is_arena_env(env: gym.Env) -> bool:
    """Whether ``env`` (possibly wrapped) is the built-in arena, whose task Deep PILCO builds itself."""
    return isinstance(env.unwrapped, ArenaEnv)
