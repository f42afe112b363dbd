"""The columns of the two CSV files every run writes, and the builders of one row of each.

Units and meanings: docs/guide/run-format.md.

Both builders return every column but the ones the caller adds (a step row's ``episode`` and ``phase``), so a
row written anywhere (the runner, a test fixture) has one shape.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

#: episodes.csv: one row per episode, flushed when the episode ends.
EPISODE_COLUMNS: tuple[str, ...] = (
    "episode",  # 0-based index within its phase
    "phase",  # train | test
    "reward",  # episodic reward: sum of the iteration rewards (the detector's count equals the target)
    "true_reward",  # iterations whose ground-truth visible count equals the target (empty without ground truth)
    "false_pos",  # iterations rewarded by the detector but not by ground truth (empty without ground truth)
    "false_neg",  # iterations rewarded by ground truth but not by the detector (empty without ground truth)
    "optimal_reward",  # the oracle's optimum for this case (noise-free simulator)
    "n_iterations",  # iterations in the episode
    "failed_moves",  # iterations whose move did not reach its goal (steps.csv outcome other than reached)
    "compute_s",  # s, measured learning + decision time of the episode
    "exec_s",  # s, execution time (simulators: modelled robot clock / real_time_factor; robots: measured)
    "reset_s",  # s, bringing the robot back to the start (not part of exec_s)
    "wall_s",  # s, cumulative compute_s + exec_s since training began
    "algo",
    "case",
    "backend",
    "seed",
)

#: The ground-truth columns of episodes.csv: empty on a real robot and on tasks without ground truth. A run
#: written before they existed lacks them; readers fill them as unknown and resume keeps the file's own header.
GROUND_TRUTH_COLUMNS: tuple[str, ...] = ("true_reward", "false_pos", "false_neg")

#: steps.csv: one row per iteration.
STEP_COLUMNS: tuple[str, ...] = (
    "episode",
    "phase",
    "t",  # iteration within the episode, 0-based
    "action",  # 0 east, 1 north, 2 west, 3 south
    "est_x",  # m, map frame: the robot's estimated position after the move
    "est_y",
    "true_x",  # m, map frame: ground truth (empty on a real robot)
    "true_y",
    "detected",  # N_E detected by the LiDAR detector
    "true_visible",  # ground-truth visible enemies (-1 on a real robot)
    "reward",
    "reached",  # 1 if the robot reached the goal cell
    "outcome",  # why: reached, blocked, off_field, refused, nav_failed, aborted, timeout, disconnected
    "exec_s",  # s, execution time of this iteration
)

#: setup.csv: one row per process that worked on the run, appended just before that process's first episode
#: (never cut back on resume). Set-up is everything before the first episode: world, backend connection, agent,
#: warm start, checkpoint restore, compile. CPU seconds: this process (all threads) and the compilers it ran.
SETUP_COLUMNS: tuple[str, ...] = (
    "session",  # 0 for the fresh start, +1 per resume
    "started_at",  # UTC, ISO-8601: when this process's set-up began
    "resumed_at",  # finished episodes (train + test) on disk when it started (0 for a fresh start)
    "setup_s",  # s wall, from the start of set-up to the start of the first episode
    "setup_cpu_s",  # CPU s over the same span
    "compile_s",  # s wall of set-up spent compiling (0 when nothing is compiled)
    "compile_cpu_s",  # CPU s of the same
    "compile_cache",  # cold (compiled anew) | warm (loaded from the compile cache) | none (nothing compiled)
)


@dataclass
class GroundTruth:
    """An episode's reward by ground truth and the detector's confusion against it, in iterations.

    Attributes:
        reward: iterations whose ground-truth visible count equals the target.
        false_pos: iterations the detector rewarded and ground truth did not.
        false_neg: iterations ground truth rewarded and the detector did not.
    """

    reward: int = 0
    false_pos: int = 0
    false_neg: int = 0

    def add(self, *, detector: float, truth: float) -> None:
        """Count one iteration: its reward by the detector and by ground truth (each 0 or 1)."""
        self.reward += int(truth > 0)
        self.false_pos += int(detector > 0 and not truth > 0)
        self.false_neg += int(truth > 0 and not detector > 0)


def episode_row(
    *,
    episode: int,
    phase: str,
    reward: float,
    truth: GroundTruth | None,
    optimal_reward: float,
    n_iterations: int,
    failed_moves: int,
    compute_s: float,
    exec_s: float,
    reset_s: float,
    wall_s: float,
    labels: Mapping[str, Any],
) -> dict[str, Any]:
    """One episodes.csv row; ``labels`` gives the ``algo``, ``case``, ``backend`` and ``seed`` columns (seconds);
    ``truth`` None leaves the ground-truth columns empty."""
    return {
        "episode": episode,
        "phase": phase,
        "reward": reward,
        "true_reward": None if truth is None else truth.reward,
        "false_pos": None if truth is None else truth.false_pos,
        "false_neg": None if truth is None else truth.false_neg,
        "optimal_reward": optimal_reward,
        "n_iterations": n_iterations,
        "failed_moves": failed_moves,
        "compute_s": compute_s,
        "exec_s": exec_s,
        "reset_s": reset_s,
        "wall_s": wall_s,
        **{key: labels[key] for key in ("algo", "case", "backend", "seed")},
    }


def step_row(t: int, action: int | np.ndarray, reward: float, info: Mapping[str, Any]) -> dict[str, Any]:
    """The steps.csv fields of one iteration (the caller adds ``episode`` and ``phase``).

    The arena's fields (estimated and true position, detected and visible enemies, reached) come from ``info``,
    which :class:`~sim2real.envs.arena_env.ArenaEnv` fills; an env without them (a Gymnasium task) leaves those
    cells empty. A box action is written as its number (1-D) or as a JSON list.
    """
    return {
        "t": t,
        "action": action_cell(action),
        "est_x": float(info.get("est_x", math.nan)),
        "est_y": float(info.get("est_y", math.nan)),
        "true_x": float(info.get("true_x", math.nan)),
        "true_y": float(info.get("true_y", math.nan)),
        "detected": int(info["detected"]) if "detected" in info else None,
        "true_visible": int(info.get("true_visible", -1)),
        "reward": float(reward),
        "reached": bool(info.get("reached", True)),
        "outcome": str(info.get("outcome", "")),
        "exec_s": float(info.get("exec_s", 0.0)),
    }


def action_cell(action: int | np.ndarray) -> int | float | str:
    """A discrete action as its index; a box action as a float (one dimension) or a JSON list of floats."""
    if isinstance(action, int | np.integer):
        return int(action)
    values = np.asarray(action, dtype=float).ravel()
    return float(values[0]) if values.size == 1 else json.dumps([round(float(v), 6) for v in values])
