"""Seeding the data set from an earlier run (``algo.init_from=<run dir>``), from data the runner read for it.

The run format is the experiment layer's (:mod:`sim2real.experiment.runner.warm_start` reads the source run's
checkpoint and steps table); this module turns what it found into Deep PILCO episodes. Preferred source: the
source's Deep PILCO state (its exact data set, and optionally its model). Fallback for runs of any algorithm: the
train rows of its steps table, as arrays. Those have no reset observation, so the state before ``t = 0`` is the
task's nominal start observation, and no enemy-slot columns, so only the arena's default state (x, y, N_E) can be
rebuilt from them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim2real.agents.pilco.spec import PilcoSpec


@dataclass(frozen=True, kw_only=True)
class RecordedSteps:
    """Train iterations of an earlier run, in time order within each episode; every array has shape (N,)."""

    episode: np.ndarray  #: episode index (int)
    action: np.ndarray  #: move index (int)
    est_x: np.ndarray  #: estimated x after the move, m (map frame)
    est_y: np.ndarray  #: estimated y after the move, m (map frame)
    detected: np.ndarray  #: enemies detected after the move (N_E, int)
    reward: np.ndarray  #: reward of the move

    @classmethod
    def from_columns(cls, columns: Mapping[str, np.ndarray]) -> RecordedSteps:
        """From a steps table's columns (``RecordedRun.steps``: the run format's column names)."""
        ints, floats = ("episode", "action", "detected"), ("est_x", "est_y", "reward")
        return cls(
            **{name: np.asarray(columns[name], dtype=np.int64) for name in ints},
            **{name: np.asarray(columns[name], dtype=np.float32) for name in floats},
        )


def seed_episodes(
    *,
    task: PilcoSpec,
    state_format: str,
    agent_state: dict[str, Any] | None,
    steps: RecordedSteps | None,
    with_model: bool,
    source: str,
) -> tuple[list[dict[str, np.ndarray]], dict[str, Any] | None]:
    """(episodes, model state or None) from an earlier run's agent state (if it is Deep PILCO's) or its steps.

    Raises:
        ValueError: ``with_model`` but the source holds no Deep PILCO state, or neither source is usable.
    """
    if agent_state is not None and agent_state.get("format") == state_format:
        episodes = [{k: np.array(v) for k, v in ep.items()} for ep in agent_state["episodes"]]
        return episodes, (agent_state["model"] if with_model else None)
    if with_model:
        raise ValueError(f"algo.init_model = true but {source} holds no Deep PILCO checkpoint")
    if steps is None:
        raise ValueError(f"algo.init_from = {source!r} has neither a Deep PILCO checkpoint nor train steps")
    return episodes_from_steps(steps, task), None


def episodes_from_steps(steps: RecordedSteps, task: PilcoSpec) -> list[dict[str, np.ndarray]]:
    """Rebuild arena transitions from recorded train steps: obs = [est_x, est_y, -1 x slots, detected]."""
    if task.start_observation is None:
        raise ValueError("this task has no nominal start observation, so recorded steps cannot be rebuilt")
    n_obs = task.observation_space.shape[0]
    allowed = {0, 1, n_obs - 1}
    if not set(task.state_dims or []) <= allowed:
        raise ValueError(f"recorded steps hold x, y and N_E only; algo.observation_dims = {task.state_dims} needs more")
    episodes = []
    for index in np.unique(steps.episode):
        rows = steps.episode == index
        obs_next = np.full((int(rows.sum()), n_obs), -1.0, dtype=np.float32)
        obs_next[:, 0] = steps.est_x[rows]
        obs_next[:, 1] = steps.est_y[rows]
        obs_next[:, -1] = steps.detected[rows]
        obs = np.concatenate([task.start_observation[None].astype(np.float32), obs_next[:-1]])
        episodes.append(
            {
                "obs": obs,
                "actions": steps.action[rows].astype(np.int64),
                "rewards": steps.reward[rows].astype(np.float32),
                "next_obs": obs_next,
            }
        )
    return episodes
