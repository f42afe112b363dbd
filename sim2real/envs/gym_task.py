"""Tasks other than the arena: any registered Gymnasium env, run through the same runner (``task=<name>``).

``conf/task/<name>.yaml`` holds a :class:`TaskParams`. ``task=arena`` (the default) is the paper's problem, which
the ``arena``, ``case``, ``backend`` and ``detection`` groups describe; any other task names a Gymnasium env id,
and those four groups are then unused.
"""

from __future__ import annotations

import importlib
import itertools
import logging
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

from sim2real.core.checks import at_least, non_negative, require

ARENA = "arena"
#: the CSV ``backend`` column of a Gymnasium task (its ``case`` column holds the task's name)
GYM_BACKEND = "gym"
MAX_DISCRETE_ACTIONS = 1024
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
log = logging.getLogger(__name__)


@dataclass
class TaskParams:
    """``conf/task/<name>.yaml``: which environment a run trains on.

    Attributes:
        name: the task's name: the CSV ``case`` column (the ``backend`` column says ``gym``) and the run dir name
            of a Gymnasium task (``<time>_<algo>_<name>_gym_s<seed>``).
        env_id: a registered Gymnasium id (``Pendulum-v1``); null = the built-in arena.
        episode_length: steps per episode (Gymnasium's ``max_episode_steps``); null = the env's own limit.
        env_kwargs: keyword arguments of ``gym.make`` (add new ones with ``+task.env_kwargs.g=9.81``).
        step_s: seconds of system time per step, logged as ``exec_s`` (a real pendulum's control period: Pendulum
            0.05, CartPole 0.02), so that reward against minutes means minutes of interaction; 0 = none.
        optimal_return: the best possible episodic return where it is known (CartPole: the episode length), for
            the ``optimal_reward`` column and the plots' reference line; null = unknown (the column stays empty).
        model: ``"module:function"`` returning the task's differentiable reward and termination
            (a :class:`sim2real.envs.task_model.TaskModel`) for model-based agents (Deep PILCO); null = none.
        discrete_actions: for a Box action space, offer this many evenly spaced actions per dimension instead
            (a Discrete space, as DQN needs; ``action`` in steps.csv is then the index); null = the env's own space.
    """

    name: str = ARENA
    env_id: str | None = None
    episode_length: int | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    step_s: float = 0.0
    optimal_return: float | None = None
    model: str | None = None
    discrete_actions: int | None = None

    def __post_init__(self) -> None:
        require(bool(self.name), "task.name must not be empty")
        if self.env_id is None:
            return
        at_least("task.episode_length", self.episode_length, 1, optional=True)
        non_negative("task.step_s", self.step_s)
        at_least("task.discrete_actions", self.discrete_actions, 2, optional=True)
        try:
            gym.spec(self.env_id)
        except gym.error.Error as err:
            raise ValueError(f"task.env_id = {self.env_id!r} is not a registered Gymnasium env ({err})") from err

    @property
    def is_arena(self) -> bool:
        return self.env_id is None


def run_labels(*, task: str, env_id: str | None, case: str, backend: str) -> tuple[str, str]:
    """The CSV ``case`` and ``backend`` columns: the arena's case and backend, or (the task's name, ``gym``)."""
    return (case, backend) if env_id is None else (task, GYM_BACKEND)


class StepTime(gym.Wrapper):
    """Adds ``info["exec_s"]`` = ``step_s`` seconds to every step (the runner's execution clock)."""

    def __init__(self, env: gym.Env, step_s: float) -> None:
        super().__init__(env)
        self.step_s = float(step_s)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "exec_s": self.step_s}


class DiscretisedActions(gym.ActionWrapper):
    """A bounded Box action space offered as ``Discrete(n ** dims)``: n evenly spaced values per dimension.

    Action k is the k-th point of the grid ``itertools.product`` walks (the last dimension fastest).
    """

    def __init__(self, env: gym.Env, per_dim: int) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or not space.is_bounded():
            raise ValueError(f"task.discrete_actions needs a bounded Box action space, got {space}")
        low, high = space.low.ravel(), space.high.ravel()
        if per_dim**low.size > MAX_DISCRETE_ACTIONS:
            raise ValueError(
                f"task.discrete_actions = {per_dim} gives {per_dim}^{low.size} actions (at most {MAX_DISCRETE_ACTIONS})"
            )
        axes = [np.linspace(lo, hi, per_dim) for lo, hi in zip(low, high, strict=True)]
        self.values = np.array(list(itertools.product(*axes)), dtype=space.dtype).reshape(-1, *space.shape)
        self.action_space = gym.spaces.Discrete(len(self.values))

    def action(self, action: int) -> np.ndarray:
        return self.values[int(action)]


def make_task_env(task: TaskParams) -> gym.Env:
    """The Gymnasium env of a task: ``gym.make`` with its episode length, step clock and action discretisation.

    The env first passes Gymnasium's own checker (spaces, seeded resets, a step), so a bad ``env_kwargs`` value
    fails here, before a run dir gets any rows, rather than in the first episode. The checker's resets and step
    do not touch the run's randomness: the first episode resets with the run's seed.
    """
    if task.env_id is None:
        raise ValueError("task=arena is built from the arena, case, backend and detection groups")
    env = gym.make(task.env_id, max_episode_steps=task.episode_length, **task.env_kwargs)
    try:
        with warnings.catch_warnings(record=True) as notes:  # its advice (e.g. "infinite bounds") goes to the log
            warnings.simplefilter("always")
            check_env(env.unwrapped, skip_render_check=True)
        for note in notes:
            log.info("%s: Gymnasium's env checker says: %s", task.env_id, _ANSI.sub("", str(note.message)).strip())
    except Exception as err:  # any failure of a user's env is a setup error that must name the task
        env.close()
        raise ValueError(
            f"{task.env_id} with env_kwargs {task.env_kwargs} fails Gymnasium's env checker: {err}"
        ) from err
    env = StepTime(env, task.step_s)
    return DiscretisedActions(env, task.discrete_actions) if task.discrete_actions else env


def load_task_model(task: TaskParams) -> Any:
    """Call the task's ``model`` function (``"module:function"``); None when the task has none."""
    if task.model is None:
        return None
    module, _, name = task.model.partition(":")
    try:
        factory: Callable[[], Any] = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as err:
        raise ValueError(f"task.model = {task.model!r} cannot be imported ({err})") from err
    return factory()
