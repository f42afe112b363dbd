"""Per-run quantities the figures and the summary share: training time axes and the cost of reaching a reward.

Training time of an episode is ``compute_s + exec_s`` (``--time-axis total``, the paper's "total training time":
learning + decision time plus the robot's execution time; resets are not counted) or ``compute_s`` alone
(``--time-axis compute``). Cumulative times are taken over training episodes in order, in minutes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim2real.analysis.runs import Run
from sim2real.analysis.stats import first_reaching

TIME_AXES = ("total", "compute")


def episode_seconds(run: Run, time_axis: str = "total") -> np.ndarray:
    """Training time of each training episode, seconds."""
    if time_axis not in TIME_AXES:
        raise ValueError(f"time axis = {time_axis!r} must be one of {TIME_AXES}")
    train = run.train
    seconds = train["compute_s"].to_numpy(dtype=float)
    if time_axis == "total":
        seconds = seconds + train["exec_s"].to_numpy(dtype=float)
    return seconds


def cumulative_minutes(run: Run, time_axis: str = "total") -> np.ndarray:
    """Training time elapsed at the end of each training episode, minutes."""
    return np.cumsum(episode_seconds(run, time_axis)) / 60.0


@dataclass(frozen=True)
class Reaching:
    """The cost of one run to reach a training reward: None fields when it never did.

    Attributes:
        episodes: training episodes up to and including the first that reached it (1 = the first episode).
        iterations: iterations (moves) executed up to and including that episode.
        minutes: training time up to and including that episode, minutes.
        budget_episodes, budget_iterations, budget_minutes: what the whole run spent (a lower bound when not reached).
    """

    episodes: int | None
    iterations: int | None
    minutes: float | None
    budget_episodes: int
    budget_iterations: int
    budget_minutes: float

    @property
    def reached(self) -> bool:
        return self.episodes is not None


def reaching(run: Run, threshold: float, time_axis: str = "total") -> Reaching:
    """When ``run`` first earned a training episodic reward of at least ``threshold``."""
    train = run.train
    iterations = np.cumsum(train["n_iterations"].to_numpy(dtype=float))
    minutes = cumulative_minutes(run, time_axis)
    index = first_reaching(train["reward"].to_numpy(dtype=float), threshold)
    budget = (len(train), int(iterations[-1]) if len(train) else 0, float(minutes[-1]) if len(train) else 0.0)
    if index is None:
        return Reaching(None, None, None, *budget)
    return Reaching(index + 1, int(iterations[index]), float(minutes[index]), *budget)
