"""Statistics over seeds: mean with a 95 % band, rolling means, a common time grid, first threshold crossing.

Matrices are ``values_SP``: one row per seed (run), one column per point (episode or grid time); NaN where a seed
has no data there. A point's mean uses the seeds present; the band needs at least two of them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

CI_METHODS = ("t", "bootstrap")


def t_quantile_975(dof: int | np.ndarray) -> float | np.ndarray:
    """The 0.975 quantile of Student's t with ``dof`` degrees of freedom (at least 1): the 95 % interval's factor."""
    if np.any(np.asarray(dof) < 1):
        raise ValueError(f"degrees of freedom = {dof} must be at least 1")
    return scipy_stats.t.ppf(0.975, dof)


@dataclass(frozen=True)
class Band:
    """Per-point mean and 95 % interval over seeds; ``count`` seeds contributed to each point."""

    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    count: np.ndarray


def mean_band(values_SP: np.ndarray, method: str = "t", resamples: int = 2000, seed: int = 0) -> Band:
    """Mean over seeds and its 95 % confidence interval (t-interval or percentile bootstrap over seeds).

    Points with fewer than two seeds get ``low = high = mean`` (no band).
    """
    if method not in CI_METHODS:
        raise ValueError(f"ci = {method!r} must be one of {CI_METHODS}")
    values_SP = np.atleast_2d(np.asarray(values_SP, dtype=float))
    count = np.sum(~np.isnan(values_SP), axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(values_SP, axis=0)
        if method == "t":
            low, high = _t_interval(values_SP, mean, count)
        else:
            low, high = _bootstrap_interval(values_SP, resamples, seed)
    thin = count < 2
    low, high = np.where(thin, mean, low), np.where(thin, mean, high)
    return Band(mean, low, high, count)


def _t_interval(values_SP: np.ndarray, mean: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    std = np.nanstd(values_SP, axis=0, ddof=1)
    quantile = np.where(count >= 2, t_quantile_975(np.maximum(count - 1, 1)), np.nan)
    half = quantile * std / np.sqrt(np.maximum(count, 1))
    return mean - half, mean + half


def _bootstrap_interval(values_SP: np.ndarray, resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Percentile bootstrap of the mean over seeds (scipy.stats.bootstrap): the same resampled seeds for every
    point, each point's mean over the seeds present there."""
    if values_SP.shape[0] < 2:
        return values_SP[0], values_SP[0]
    result = scipy_stats.bootstrap(
        (values_SP,),
        np.nanmean,
        n_resamples=resamples,
        axis=0,
        vectorized=True,
        method="percentile",
        confidence_level=0.95,
        rng=np.random.default_rng(seed),
    )
    return result.confidence_interval.low, result.confidence_interval.high


def rolling_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Centred rolling mean over ``window`` neighbouring episodes (fewer at the ends); NaN stays NaN."""
    if window <= 1:
        return np.asarray(values, dtype=float)
    series = pd.Series(np.asarray(values, dtype=float))
    smoothed = series.rolling(window, center=True, min_periods=1).mean().to_numpy()
    return np.where(np.isnan(series.to_numpy()), np.nan, smoothed)


def episode_matrix(series: list[np.ndarray]) -> np.ndarray:
    """Stack per-seed series of different lengths into (seeds, max length), NaN-padded."""
    length = max((len(s) for s in series), default=0)
    out = np.full((len(series), length), np.nan)
    for i, s in enumerate(series):
        out[i, : len(s)] = s
    return out


def time_grid_matrix(
    times: list[np.ndarray], values: list[np.ndarray], points: int = 300, grid: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Put seeds on a common time grid by step-wise (previous-value) interpolation.

    Args:
        times: per seed, the (increasing) time at which each episode ended.
        values: per seed, the value of each episode.
        points: grid size; the grid runs from 0 to the latest end time over seeds.
        grid: the grid itself (increasing times), instead of ``points`` evenly spaced ones (e.g. geometric, for a
            logarithmic axis).

    Returns:
        (grid, values_SP): at grid time g a seed holds the value of its last episode ended by g, and NaN before
        its first episode ended or after its last one (a seed contributes only where it has data).
    """
    if grid is None:
        end = max((float(t[-1]) for t in times if len(t)), default=0.0)
        grid = np.linspace(0.0, end, points)
    out = np.full((len(times), len(grid)), np.nan)
    for i, (t, v) in enumerate(zip(times, values, strict=True)):
        if not len(t):
            continue
        index = np.searchsorted(np.asarray(t, dtype=float), grid, side="right") - 1
        inside = (index >= 0) & (grid <= t[-1] + 1e-12)
        out[i, inside] = np.asarray(v, dtype=float)[index[inside]]
    return grid, out


def first_reaching(rewards: np.ndarray, threshold: float) -> int | None:
    """0-based index of the first episode whose reward is at least ``threshold`` (1e-9 tolerance), else None."""
    hits = np.flatnonzero(np.asarray(rewards, dtype=float) >= threshold - 1e-9)
    return int(hits[0]) if hits.size else None
