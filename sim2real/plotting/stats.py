"""Statistics over seeds: mean with a 95 % band, rolling means, a common time grid, first threshold crossing.

Matrices are ``values_SP``: one row per seed (run), one column per point (episode or grid time); NaN where a seed
has no data there. A point's mean uses the seeds present; the band needs at least two of them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: Two-sided 95 % quantiles of Student's t (0.975 quantile) by degrees of freedom; scipy is not a dependency.
_T975 = {
    1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228,
    11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093, 20: 2.086,
    21: 2.080, 22: 2.074, 23: 2.069, 24: 2.064, 25: 2.060, 26: 2.056, 27: 2.052, 28: 2.048, 29: 2.045, 30: 2.042,
    40: 2.021, 60: 2.000, 120: 1.980,
}  # fmt: skip
CI_METHODS = ("t", "bootstrap")


def t_quantile_975(dof: int) -> float:
    """The 0.975 quantile of Student's t with ``dof`` degrees of freedom (table; linear between 30, 40, 60, 120)."""
    if dof < 1:
        raise ValueError(f"degrees of freedom = {dof} must be at least 1")
    if dof in _T975:
        return _T975[dof]
    if dof > 120:
        return 1.960
    known = sorted(_T975)
    upper = next(k for k in known if k > dof)
    lower = max(k for k in known if k < dof)
    frac = (dof - lower) / (upper - lower)
    return _T975[lower] + frac * (_T975[upper] - _T975[lower])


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
    quantile = np.array([t_quantile_975(int(n) - 1) if n >= 2 else np.nan for n in count])
    half = quantile * std / np.sqrt(np.maximum(count, 1))
    return mean - half, mean + half


def _bootstrap_interval(values_SP: np.ndarray, resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Percentile bootstrap over seeds, resampling each point's present seeds."""
    rng = np.random.default_rng(seed)
    n_seeds = values_SP.shape[0]
    pick_BS = rng.integers(0, n_seeds, size=(resamples, n_seeds))
    means_BP = np.nanmean(values_SP[pick_BS], axis=1)
    return np.nanpercentile(means_BP, 2.5, axis=0), np.nanpercentile(means_BP, 97.5, axis=0)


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
    times: list[np.ndarray], values: list[np.ndarray], points: int = 300
) -> tuple[np.ndarray, np.ndarray]:
    """Put seeds on a common time grid by step-wise (previous-value) interpolation.

    Args:
        times: per seed, the (increasing) time at which each episode ended.
        values: per seed, the value of each episode.
        points: grid size; the grid runs from 0 to the latest end time over seeds.

    Returns:
        (grid, values_SP): at grid time g a seed holds the value of its last episode ended by g, and NaN before
        its first episode ended or after its last one (a seed contributes only where it has data).
    """
    end = max((float(t[-1]) for t in times if len(t)), default=0.0)
    grid = np.linspace(0.0, end, points)
    out = np.full((len(times), points), np.nan)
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
