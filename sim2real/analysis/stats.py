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


def first_sustained(rewards: np.ndarray, threshold: float, length: int) -> int | None:
    """0-based index of the first episode from which ``length`` consecutive episodes all reach ``threshold``
    (1e-9 tolerance), else None (also when there are fewer than ``length`` episodes)."""
    hit = np.asarray(rewards, dtype=float) >= threshold - 1e-9
    if length < 1:
        raise ValueError(f"length = {length} must be at least 1")
    if hit.size < length:
        return None
    runs = np.convolve(hit.astype(int), np.ones(length, dtype=int), mode="valid")  # hits in each window
    starts = np.flatnonzero(runs == length)
    return int(starts[0]) if starts.size else None


@dataclass(frozen=True)
class PairedTest:
    """A one-sided Wilcoxon signed-rank test of ``first > second``, paired.

    Attributes:
        seeds: pairs with both values; ``zero_differences``: pairs whose rounded difference is 0 (dropped before
            ranking, Wilcoxon's own treatment: scipy's ``zero_method="wilcox"``); ``pairs``: the pairs the test
            counts (``seeds - zero_differences``).
        mean_difference: mean of ``first - second`` over all ``seeds`` pairs (unrounded).
        statistic: the sum of the ranks of the positive differences (ties share their mean rank).
        p_value: the exact one-sided p (every sign assignment of the ``pairs`` differences enumerated, so ties
            are handled exactly); NaN with fewer than 2 ``pairs``.
    """

    seeds: int
    zero_differences: int
    pairs: int
    mean_difference: float
    statistic: float
    p_value: float


def paired_signed_rank(first: np.ndarray, second: np.ndarray, resolution: float) -> PairedTest:
    """One-sided signed-rank test that ``first`` exceeds ``second`` (paired arrays of equal length).

    The differences are rounded to multiples of ``resolution`` (the reward's: 0.1 for the mean of 10 whole test
    rewards) before ranking, so floating-point noise splits no tie and makes no zero non-zero. The p-value is
    the exact permutation distribution of the statistic over the sign flips of the non-zero differences
    (``scipy.stats.wilcoxon`` with a ``PermutationMethod`` of unlimited resamples: exact with ties).
    """
    a, b = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples of different shapes {a.shape} and {b.shape}")
    units = np.round((a - b) / resolution).astype(int)  # differences in whole resolution steps
    nonzero = units[units != 0]
    mean = float(np.mean(a - b)) if a.size else float("nan")
    if nonzero.size < 2:
        return PairedTest(a.size, int(a.size - nonzero.size), int(nonzero.size), mean, float("nan"), float("nan"))
    # every sign assignment (2**pairs of them), with the statistic evaluated on all of them at once: what
    # scipy.stats.wilcoxon(method=PermutationMethod(n_resamples=inf)) computes, whose statistic is called once
    # per sign assignment (a second per test at 13 pairs)
    result = scipy_stats.permutation_test(
        (nonzero,),
        _positive_rank_sum,
        permutation_type="samples",
        vectorized=True,
        n_resamples=np.inf,
        alternative="greater",
        axis=-1,
    )
    return PairedTest(
        a.size, int(a.size - nonzero.size), int(nonzero.size), mean, float(result.statistic), float(result.pvalue)
    )


def _positive_rank_sum(differences: np.ndarray, axis: int = -1) -> np.ndarray:
    """The signed-rank statistic along ``axis``: the sum of the ranks of |d| (ties share their mean rank) over
    the positive differences d (none is zero here: the caller drops them, as ``zero_method="wilcox"`` does)."""
    ranks = scipy_stats.rankdata(np.abs(differences), axis=axis)
    return np.sum(np.where(differences > 0, ranks, 0.0), axis=axis)


def holm(p_values: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (NaN entries are not in the family and stay NaN).

    The i-th smallest of m p-values becomes max over j <= i of min(1, (m - j + 1) p_(j)); a test is significant
    at level alpha for the family exactly when its adjusted p is at most alpha. (scipy has Benjamini-Hochberg,
    not Holm.)
    """
    p = np.asarray(p_values, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    known = np.flatnonzero(~np.isnan(p))
    order = known[np.argsort(p[known], kind="stable")]
    m = order.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted
