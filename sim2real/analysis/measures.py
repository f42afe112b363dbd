"""Per-run quantities the figures and the summary share: time axes, each run's own optimum, reaching it, and the
detector's confusion.

Training time of an episode is ``compute_s + exec_s`` (``--time-axis total``, the paper's "total training time":
learning + decision time plus the robot's execution time; resets are not counted) or ``compute_s`` alone
(``--time-axis compute``). Cumulative times are taken over training episodes in order, in minutes. Set-up
(building, warm starts, compiling: ``setup.csv``) is never in an episode's ``compute_s``; it is reported apart.

**Each run is judged against its own field.** The reward a run must reach is its field's optimum for the
detector's reward, rounded to a whole reward (episode rewards are whole numbers): ``field.json``'s
``expected_optimum`` (the best mean episodic reward under the field's noise) where the run wrote one, else its
logged ``optimal_reward``. Without a gap both cases give 8, the nominal optimum. The ground-truth reward is judged
against the field's ``true_optimum`` (noise-free, the truly visible count; without a gap: the nominal optimum).

**Two ways of reaching it.** The paper's: the first training episode whose reward reaches the target (luck meets
it: a random policy does on 1v1). The sustained one: the first training episode *from which* ``sustain``
consecutive training episodes all reach it (a run shorter than that never can).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from sim2real.analysis.groups import config_value
from sim2real.analysis.runs import Run
from sim2real.analysis.stats import first_reaching, first_sustained

TIME_AXES = ("total", "compute")
#: consecutive training episodes at the target that make reaching it sustained (``--sustain``)
SUSTAIN_EPISODES = 3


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


def run_gap(run: Run) -> str:
    """``backend.gap.name`` of a run (``none`` without a gap block)."""
    value = config_value(run.config, "backend.gap.name")
    return "none" if value is None else str(value)


def _record_number(run: Run, key: str) -> float | None:
    value = (run.field_record or {}).get(key)
    return float(value) if isinstance(value, int | float) and np.isfinite(value) else None


def run_optimum(run: Run) -> float:
    """The optimum of the detector's reward on the run's field: ``field.json``'s ``expected_optimum``, else the
    logged ``optimal_reward`` (NaN when neither is known)."""
    expected = _record_number(run, "expected_optimum")
    if expected is not None:
        return expected
    return float(run.optimal_reward) if run.optimal_reward is not None else float("nan")


def run_true_optimum(run: Run) -> float:
    """The optimum of the ground-truth reward on the run's field: ``field.json``'s ``true_optimum``; without a gap
    the nominal optimum (the oracle works on ground-truth visibility); NaN where unknown (a real robot)."""
    recorded = _record_number(run, "true_optimum")
    if recorded is not None:
        return recorded
    simulated = run.field_record is not None and not (run.field_record or {}).get("gap_active", False)
    return float(run.optimal_reward) if simulated and run.optimal_reward is not None else float("nan")


def target_reward(run: Run, threshold: float = 1.0) -> float:
    """The training reward a run must reach: ``threshold`` x its field's optimum, rounded to a whole reward."""
    return float(np.floor(threshold * run_optimum(run) + 0.5))


@dataclass(frozen=True)
class Reaching:
    """The cost of one run to reach a training reward: None fields when it never did.

    Attributes:
        episodes: training episodes up to and including the first that reached it (1 = the first episode); for the
            sustained rule, the first of the consecutive episodes that all reached it.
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


def reaching(run: Run, target: float, time_axis: str = "total", sustain: int = 1) -> Reaching:
    """When ``run`` first earned a training episodic reward of at least ``target`` (``sustain`` = 1), or first began
    ``sustain`` consecutive training episodes that all did."""
    train = run.train
    iterations = np.cumsum(train["n_iterations"].to_numpy(dtype=float))
    minutes = cumulative_minutes(run, time_axis)
    rewards = train["reward"].to_numpy(dtype=float)
    index = first_reaching(rewards, target) if sustain <= 1 else first_sustained(rewards, target, sustain)
    budget = (len(train), int(iterations[-1]) if len(train) else 0, float(minutes[-1]) if len(train) else 0.0)
    if index is None:
        return Reaching(None, None, None, *budget)
    return Reaching(index + 1, int(iterations[index]), float(minutes[index]), *budget)


@dataclass(frozen=True)
class Confusion:
    """The detector's reward against ground truth over some episodes, in iterations.

    Attributes:
        detector: iterations the detector rewarded; ``truth``: iterations ground truth rewarded;
        true_pos: iterations both rewarded; ``episodes``: episodes with ground truth counted.
    """

    detector: int = 0
    truth: int = 0
    true_pos: int = 0
    episodes: int = 0

    @property
    def precision(self) -> float:
        """Of the iterations the detector rewarded, the share ground truth rewarded too (NaN when none)."""
        return self.true_pos / self.detector if self.detector else float("nan")

    @property
    def recall(self) -> float:
        """Of the iterations ground truth rewarded, the share the detector rewarded too (NaN when none)."""
        return self.true_pos / self.truth if self.truth else float("nan")

    def counts(self) -> tuple[float, float, float]:
        """(detector, truth, true_pos) iterations; NaN each when no episode had ground truth (a real robot)."""
        if not self.episodes:
            return float("nan"), float("nan"), float("nan")
        return self.detector, self.truth, self.true_pos

    def __add__(self, other: Confusion) -> Confusion:
        return Confusion(
            self.detector + other.detector,
            self.truth + other.truth,
            self.true_pos + other.true_pos,
            self.episodes + other.episodes,
        )


def or_nan(value: float | None) -> float:
    """``value`` as a float, NaN for None (a measure that was never reached)."""
    return float("nan") if value is None else float(value)


def confusion(episodes: pd.DataFrame) -> Confusion:
    """The detector's confusion over the ``episodes`` rows that have ground truth (``true_reward`` known)."""
    known = episodes[episodes["true_reward"].notna()]
    detector = int(known["reward"].sum())
    return Confusion(detector, int(known["true_reward"].sum()), detector - int(known["false_pos"].sum()), len(known))


def setup_seconds(run: Run) -> tuple[float, float]:
    """(set-up, of which compiling) wall seconds of every process that worked on the run (``setup.csv``); NaN
    for a run written before set-up was measured apart."""
    if run.setup is None or run.setup.empty:
        return float("nan"), float("nan")
    return float(run.setup["setup_s"].sum()), float(run.setup["compile_s"].sum())


def reference_line(runs: list[Run]) -> tuple[float, str] | None:
    """The optimum to draw over a panel of ``runs``' detector rewards and the label that names it: the oracle's
    when no run recorded a field, else the mean of their fields' expected optima; None when unknown."""
    optima = [value for run in runs if np.isfinite(value := run_optimum(run))]
    if not optima:
        return None
    mean = float(np.mean(optima))
    if all(run.field_record is None for run in runs):
        return mean, f"oracle optimum ({mean:g})"
    fields = len({(run.seed, run_gap(run)) for run in runs})
    what = "the field's expected optimum" if fields == 1 else f"the fields' expected optimum (mean of {fields})"
    return mean, f"{what}: {mean:.3g}"
