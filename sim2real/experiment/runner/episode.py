"""One episode of any algorithm: the single loop that every agent and backend goes through, with its clocks.

Clocks (seconds):

- ``compute_s``: wall time measured with ``time.perf_counter`` inside the agent's ``act``, ``observe`` and
  ``end_episode``: deciding and learning (``compute_cpu_s``: the process's CPU time over the same calls, all
  threads; benchmarks report it beside the wall time, it is not a CSV column).
- ``exec_s``: the sum of the environment's ``info["exec_s"]``: the robot's execution time (simulators: the
  modelled robot clock divided by their real_time_factor; a real robot: measured). The simulator's own
  computation is not counted: it stands in for a robot.
- ``reset_s``: bringing the robot back to the start: measured wall time of ``env.reset`` on a backend that
  measures time (a real robot), else the reset's modelled ``info["exec_s"]`` (simulators: 0, the modelled
  reset is free). Not part of ``exec_s`` or ``wall_s``.

Ground truth: where the env reports ``info["true_reward"]`` (the arena on a simulator: 1.0 when the ground-truth
visible count equals the target) for every iteration, the episode counts it and the detector's false positives
and negatives against it (:class:`~sim2real.experiment.runformat.columns.GroundTruth`); otherwise (a real robot,
a Gymnasium task) ``EpisodeResult.truth`` is None.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from sim2real.agents.base import Agent
from sim2real.envs.capabilities import runs_on_wall_clock
from sim2real.experiment.runformat.columns import GroundTruth, step_row


@dataclass
class EpisodeResult:
    """What one episode produced: totals for episodes.csv and one dict per iteration for steps.csv."""

    reward: float = 0.0
    n_iterations: int = 0
    failed_moves: int = 0
    compute_s: float = 0.0
    compute_cpu_s: float = 0.0
    exec_s: float = 0.0
    reset_s: float = 0.0
    truth: GroundTruth | None = field(default_factory=GroundTruth)
    diagnostics: dict[str, float] = field(default_factory=dict)

    def count_truth(self, detector_reward: float, info: dict[str, Any]) -> None:
        """Add one iteration to ``truth``; an iteration without ground truth makes the whole episode's None."""
        true_reward = info.get("true_reward")
        if self.truth is None or true_reward is None or not math.isfinite(float(true_reward)):
            self.truth = None
            return
        self.truth.add(detector=detector_reward, truth=float(true_reward))


def env_action(env: gym.Env, action: Any) -> int | np.ndarray:
    """The agent's action in the form ``env.step`` takes: an int for Discrete spaces, else an array of the
    space's dtype and shape."""
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        return int(action)
    return np.asarray(action, dtype=space.dtype).reshape(space.shape)


def _reset(env: gym.Env, seed: int | None) -> tuple[np.ndarray, float]:
    """Reset ``env``; returns the first observation and reset_s (see the module docstring)."""
    start = time.perf_counter()
    obs, info = env.reset(seed=seed)
    measured = time.perf_counter() - start
    return obs, measured if runs_on_wall_clock(env) else float(info.get("exec_s", 0.0))


def run_episode(
    env: gym.Env,
    agent: Agent,
    learn: bool,
    seed: int | None = None,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> EpisodeResult:
    """Run one episode until the env terminates or truncates.

    Args:
        env: the environment (reset here, with ``seed`` when given).
        agent: explores and learns (``observe``, ``end_episode``) when ``learn``; acts greedily otherwise.
        learn: True for training episodes, False for test episodes.
        seed: passed to ``env.reset`` (the first episode of a run only).
        on_step: called with each iteration's :func:`step_row` as soon as it finishes.
    """
    result = EpisodeResult()
    obs, result.reset_s = _reset(env, seed)
    done = False
    while not done:
        with _computing(result):
            action = env_action(env, agent.act(obs, explore=learn))
        next_obs, reward, terminated, truncated, info = env.step(action)
        if learn:
            with _computing(result):
                agent.observe(obs, action, float(reward), next_obs, bool(terminated), bool(truncated))
        row = step_row(result.n_iterations, action, float(reward), info)
        result.exec_s += row["exec_s"]
        result.reward += float(reward)
        result.count_truth(float(reward), info)
        result.failed_moves += 0 if row["reached"] else 1
        result.n_iterations += 1
        if on_step is not None:
            on_step(row)
        obs, done = next_obs, bool(terminated or truncated)
    if learn:
        with _computing(result):
            result.diagnostics = dict(agent.end_episode() or {})
    return result


@contextmanager
def _computing(result: EpisodeResult) -> Iterator[None]:
    """Add the wall and CPU seconds of the enclosed agent call to ``result.compute_s`` / ``compute_cpu_s``."""
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        result.compute_s += time.perf_counter() - wall
        result.compute_cpu_s += time.process_time() - cpu
