"""``curves_<case>.png``: training reward against episodes and against training minutes (the paper's Figs. 6, 7).

One file per case, one panel per backend. Per algorithm (its most common variant, see
:func:`sim2real.plotting.groups.primary_groups`): the mean over seeds against episodes (solid, bottom axis, with
its 95 % band) and against training minutes (dashed, top axis; mean only: a second band over the first made the
panels unreadable). DQL and the random policy are drawn as the
centred rolling mean of ``window`` neighbouring episodes (computed per seed, then averaged), with the raw mean as a
thin line underneath; Deep PILCO is drawn raw. On the time axis seeds are put on a common grid, each contributing
only between its first and last episode. On both axes a point is drawn only where at least half of the seeds
have data (so the end of a curve does not follow the single longest seed). The oracle's optimum is the dotted
black line.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from sim2real.plotting.groups import RunGroup, primary_groups
from sim2real.plotting.measures import cumulative_minutes
from sim2real.plotting.options import ROLLING_ALGOS, FigureSkipped, PlotOptions
from sim2real.plotting.stats import Band, episode_matrix, mean_band, rolling_mean, time_grid_matrix
from sim2real.plotting.style import algo_colour, algo_name, backend_name, backend_order, save_figure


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
    ax: Axes,
    x: np.ndarray,
    band: Band,
    colour: str,
    style: str,
    alpha: float,
    label: str | None,
    clip: tuple[float, float],
) -> None:
    """Mean line and its shaded 95 % band, the band clipped to the possible rewards ``clip``."""
    ax.fill_between(x, np.clip(band.low, *clip), np.clip(band.high, *clip), color=colour, alpha=alpha, linewidth=0)
    ax.plot(x, band.mean, color=colour, linestyle=style, linewidth=1.8, label=label)


def majority_only(band: Band, n_runs: int) -> Band:
    """The band with NaN (not drawn) where fewer than half of the ``n_runs`` seeds have data.

    Without this, the end of a curve follows the one longest seed and jumps.
    """
    keep = band.count >= max(1, int(np.ceil(n_runs / 2)))
    return Band(*(np.where(keep, values, np.nan) for values in (band.mean, band.low, band.high)), band.count)


def draw_reward_vs_episodes(ax: Axes, group: RunGroup, options: PlotOptions, label: str, colour: str) -> None:
    """Solid mean (rolling for noisy learners) with band against 1-based episode number; thin raw mean below."""
    raw, drawn = reward_series(group, options.window)
    episodes = np.arange(1, max(len(r) for r in raw) + 1)
    if group.key.algo in ROLLING_ALGOS and options.window > 1:
        raw_mean = majority_only(mean_band(episode_matrix(raw), options.ci), len(raw)).mean
        ax.plot(episodes, raw_mean, color=colour, linewidth=0.7, alpha=0.45)
    band = majority_only(mean_band(episode_matrix(drawn), options.ci), len(drawn))
    draw_band(ax, episodes, band, colour, "-", 0.15, label, reward_range(group))


def _draw_reward_vs_minutes(ax: Axes, group: RunGroup, options: PlotOptions, colour: str) -> float:
    _, drawn = reward_series(group, options.window)
    times = [cumulative_minutes(run, options.time_axis) for run in group.runs]
    grid, values_SP = time_grid_matrix(times, drawn)
    mean = majority_only(mean_band(values_SP, options.ci), len(drawn)).mean
    ax.plot(grid, mean, color=colour, linestyle="--", linewidth=1.6)
    return float(grid[-1]) if len(grid) else 0.0


def _draw_panel(ax: Axes, groups: list[RunGroup], options: PlotOptions) -> None:
    top = ax.twiny()
    top.grid(False)
    end_minutes = 0.0
    for group in groups:
        colour = algo_colour(group.key.algo)
        draw_reward_vs_episodes(ax, group, options, algo_name(group.key.algo, group.key.variant_label), colour)
        end_minutes = max(end_minutes, _draw_reward_vs_minutes(top, group, options, colour))
    optimum = max((g.optimal_reward for g in groups if g.optimal_reward is not None), default=None)
    if optimum is not None:
        ax.axhline(optimum, color="black", linestyle=":", linewidth=1.3, label=f"oracle optimum ({optimum:g})")
    ax.set_xlabel("training episode (solid lines)")
    ax.set_ylabel("training episodic reward")
    top.set_xlabel(f"{options.time_label} (dashed lines)")
    top.set_xlim(0, max(end_minutes, 1e-6) * 1.02)
    ax.set_xlim(0.5, ax.get_xlim()[1])
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    seeds = ", ".join(f"{algo_name(g.key.algo)} {len(g.runs)}" for g in groups)
    ax.set_title(f"{backend_name(groups[0].key.backend)}\nseeds: {seeds}", pad=8, fontsize=11)


def _legend_handles(ax: Axes, options: PlotOptions, smoothed: bool) -> list[Line2D]:
    handles = list(ax.get_legend_handles_labels()[0])
    handles.append(Line2D([], [], color="0.3", linestyle="-", label="vs episodes (bottom axis)"))
    handles.append(Line2D([], [], color="0.3", linestyle="--", label="vs training minutes (top axis)"))
    if smoothed:
        handles.append(
            Line2D(
                [],
                [],
                color="0.3",
                linewidth=0.7,
                alpha=0.6,
                label=f"raw mean (bold: rolling mean of {options.window})",
            )
        )
    return handles


def make_curves(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``curves_<case>`` for every case with training episodes."""
    chosen = [g for g in primary_groups(groups) if any(len(r.train) for r in g.runs)]
    if not chosen:
        raise FigureSkipped("no training episodes")
    paths = []
    for case in sorted({g.key.case for g in chosen}):
        in_case = [g for g in chosen if g.key.case == case]
        backends = sorted({g.key.backend for g in in_case}, key=backend_order)
        fig, axes = plt.subplots(1, len(backends), figsize=(6.4 * len(backends), 4.8), sharey=True, squeeze=False)
        for ax, backend in zip(axes[0], backends, strict=True):
            _draw_panel(ax, [g for g in in_case if g.key.backend == backend], options)
        smoothed = any(g.key.algo in ROLLING_ALGOS for g in in_case) and options.window > 1
        fig.suptitle(f"Training reward, case {case} (mean over seeds, 95 % {_ci_name(options)} band)", y=1.0)
        handles = _unique(h for ax in axes[0] for h in _legend_handles(ax, options, smoothed))
        fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(4, len(handles)))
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
