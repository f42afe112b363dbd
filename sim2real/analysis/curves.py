"""``curves_<case>.png``: training reward against episodes and against training minutes (the paper's Figs. 6, 7).

One file per case; one row of panels per backend, **episodes** on the left and **training minutes** (compute +
execution, or compute only) on the right, as in the paper. Both x axes are logarithmic, so Deep PILCO's
10-30 episodes and DQL's hundreds (and minutes against hours) are all readable on one axis. Per algorithm (its
most common variant, see :func:`sim2real.analysis.groups.primary_groups`): the mean over seeds with its 95 %
band. DQL and the random policy are drawn as the centred rolling mean of ``window`` neighbouring episodes
(computed per seed, then averaged) over a thin raw mean; Deep PILCO is drawn raw. Against minutes the seeds are
put on a common, geometrically spaced time grid, each contributing only between its first and last episode. On
both axes a point is drawn only where at least half of the seeds have data. Dotted black: the optimum of the
runs' fields (the oracle's without a field record; else the mean of their expected optima, :mod:`.measures`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

from sim2real.analysis.groups import RunGroup, primary_groups
from sim2real.analysis.measures import cumulative_minutes, reference_line
from sim2real.analysis.options import ROLLING_ALGOS, FigureSkipped, PlotOptions
from sim2real.analysis.stats import Band, episode_matrix, mean_band, rolling_mean, time_grid_matrix
from sim2real.analysis.style import Colour, algo_colour, algo_name, backend_name, backend_order, save_figure

#: tick values of the logarithmic axes (episodes and minutes)
LOG_TICKS = (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
TIME_POINTS = 300  #: points of the common time grid


def reward_series(group: RunGroup, window: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per run: (raw training rewards, rewards as drawn): rolling mean for ROLLING_ALGOS, else raw."""
    raw = [run.train["reward"].to_numpy(dtype=float) for run in group.runs]
    smooth = group.key.algo in ROLLING_ALGOS and window > 1
    return raw, [rolling_mean(r, window) if smooth else r for r in raw]


def reward_range(group: RunGroup) -> tuple[float, float]:
    """Possible episodic rewards: 0 (or the lowest logged) to the most iterations per episode (reward <= 1 each)."""
    train = [run.train for run in group.runs]
    low = min(0.0, *(float(t["reward"].min()) for t in train if len(t)))
    high = max(float(t["n_iterations"].max()) for t in train if len(t))
    return low, max(high, low)


def draw_band(
    ax: Axes, x: np.ndarray, band: Band, colour: Colour, alpha: float, label: str | None, clip: tuple[float, float]
) -> None:
    """Mean line and its shaded 95 % band, the band clipped to the possible rewards ``clip``."""
    ax.fill_between(x, np.clip(band.low, *clip), np.clip(band.high, *clip), color=colour, alpha=alpha, linewidth=0)
    ax.plot(x, band.mean, color=colour, linewidth=1.8, label=label)


def majority_only(band: Band, n_runs: int) -> Band:
    """The band with NaN (not drawn) where fewer than half of the ``n_runs`` seeds have data.

    Without this, the end of a curve follows the one longest seed and jumps.
    """
    keep = band.count >= max(1, int(np.ceil(n_runs / 2)))
    mean, low, high = (np.where(keep, values, np.nan) for values in (band.mean, band.low, band.high))
    return Band(mean, low, high, band.count)


def _thin_raw_mean(
    ax: Axes, x: np.ndarray, raw_SP: np.ndarray, n_runs: int, options: PlotOptions, colour: Colour
) -> None:
    raw_mean = majority_only(mean_band(raw_SP, options.ci), n_runs).mean
    ax.plot(x, raw_mean, color=colour, linewidth=0.7, alpha=0.45)


def draw_reward_vs_episodes(ax: Axes, group: RunGroup, options: PlotOptions, label: str, colour: Colour) -> None:
    """Mean (rolling for noisy learners) with band against the 1-based episode number; thin raw mean below."""
    raw, drawn = reward_series(group, options.window)
    episodes = np.arange(1, max(len(r) for r in raw) + 1)
    if group.key.algo in ROLLING_ALGOS and options.window > 1:
        _thin_raw_mean(ax, episodes, episode_matrix(raw), len(raw), options, colour)
    band = majority_only(mean_band(episode_matrix(drawn), options.ci), len(drawn))
    draw_band(ax, episodes, band, colour, 0.15, label, reward_range(group))


def time_grid(times: list[np.ndarray], points: int = TIME_POINTS) -> np.ndarray:
    """A geometric grid (minutes) from the earliest first-episode end to the latest run end over ``times``."""
    starts = [float(t[0]) for t in times if len(t) and t[0] > 0]
    end = max((float(t[-1]) for t in times if len(t)), default=0.0)
    start = min(starts, default=end)
    if not end > 0:
        return np.zeros(1)
    return np.geomspace(max(start, 1e-6), max(end, start * (1 + 1e-9)), points)


def draw_reward_vs_minutes(ax: Axes, group: RunGroup, options: PlotOptions, colour: Colour) -> tuple[float, float]:
    """Mean with band against cumulative training minutes; returns the (first, last) grid time drawn."""
    raw, drawn = reward_series(group, options.window)
    times = [cumulative_minutes(run, options.time_axis) for run in group.runs]
    grid = time_grid(times)
    _, drawn_SP = time_grid_matrix(times, drawn, grid=grid)
    if group.key.algo in ROLLING_ALGOS and options.window > 1:
        _thin_raw_mean(ax, grid, time_grid_matrix(times, raw, grid=grid)[1], len(raw), options, colour)
    band = majority_only(mean_band(drawn_SP, options.ci), len(drawn))
    draw_band(ax, grid, band, colour, 0.15, None, reward_range(group))
    shown = grid[~np.isnan(band.mean)]
    return (float(shown[0]), float(shown[-1])) if len(shown) else (float(grid[0]), float(grid[-1]))


def log_axis(ax: Axes, low: float, high: float) -> None:
    """A logarithmic x axis from ``low`` to ``high`` with plain-number ticks (1, 2, 5, 10, ...)."""
    low, high = max(low, 1e-3), max(high, low * 1.5)
    ax.set_xscale("log")
    ax.set_xlim(low / 1.15, high * 1.15)
    ax.xaxis.set_major_locator(FixedLocator([t for t in LOG_TICKS if low / 1.15 <= t <= high * 1.15]))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _draw_row(axes: tuple[Axes, Axes], groups: list[RunGroup], options: PlotOptions) -> None:
    by_episode, by_minute = axes
    span = [np.inf, 0.0]
    for group in groups:
        colour = algo_colour(group.key.algo)
        draw_reward_vs_episodes(by_episode, group, options, algo_name(group.key.algo, group.key.variant_label), colour)
        first, last = draw_reward_vs_minutes(by_minute, group, options, colour)
        span = [min(span[0], first), max(span[1], last)]
    reference = reference_line([run for group in groups for run in group.runs])
    for ax in axes:
        if reference is not None:
            ax.axhline(reference[0], color="black", linestyle=":", linewidth=1.3, label=reference[1])
        ax.set_ylabel("training episodic reward")
    longest = max(len(run.train) for g in groups for run in g.runs)
    log_axis(by_episode, 1.0, float(longest))
    log_axis(by_minute, span[0], span[1])
    by_episode.set_xlabel("training episode (log scale)")
    by_minute.set_xlabel(f"{options.time_label} (log scale)")
    seeds = ", ".join(f"{algo_name(g.key.algo)} {len(g.runs)}" for g in groups)
    where = backend_name(groups[0].key.backend)
    by_episode.set_title(f"{where}: reward vs episodes\nseeds: {seeds}", fontsize=11)
    by_minute.set_title(f"{where}: reward vs training time", fontsize=11)


def _legend_handles(axes, options: PlotOptions, smoothed: bool) -> list[Line2D]:
    handles = [h for ax in axes for h in ax.get_legend_handles_labels()[0]]
    if smoothed:
        label = f"thin: raw mean (bold: rolling mean of {options.window})"
        handles.append(Line2D([], [], color="0.3", linewidth=0.7, alpha=0.6, label=label))
    return _unique(handles)


def make_curves(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``curves_<case>`` for every case with training episodes."""
    chosen = [g for g in primary_groups(groups) if any(len(r.train) for r in g.runs)]
    if not chosen:
        raise FigureSkipped("no training episodes")
    paths = []
    for case in sorted({g.key.case for g in chosen}):
        in_case = [g for g in chosen if g.key.case == case]
        backends = sorted({g.key.backend for g in in_case}, key=backend_order)
        fig, axes = plt.subplots(len(backends), 2, figsize=(12.8, 4.3 * len(backends)), sharey=True, squeeze=False)
        for row, backend in zip(axes, backends, strict=True):
            _draw_row((row[0], row[1]), [g for g in in_case if g.key.backend == backend], options)
        smoothed = any(g.key.algo in ROLLING_ALGOS for g in in_case) and options.window > 1
        fig.suptitle(f"Training reward, case {case} (mean over seeds, 95 % {_ci_name(options)} band)", y=1.0)
        handles = _legend_handles(axes.ravel(), options, smoothed)
        fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(5, len(handles)))
        fig.tight_layout()
        paths += save_figure(fig, options.out_dir, f"curves_{case}", options.formats)
    return paths


def _unique(handles) -> list:
    seen, out = set(), []
    for handle in handles:
        if handle.get_label() not in seen:
            seen.add(handle.get_label())
            out.append(handle)
    return out


def _ci_name(options: PlotOptions) -> str:
    return "t-interval" if options.ci == "t" else "bootstrap"
