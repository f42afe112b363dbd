"""``sim_vs_real.png``: iterations and training time needed to reach the optimum, per algo x backend (Fig. 10).

Each run is judged against its own field (:func:`.measures.target_reward`: ``options.threshold`` x its field's
optimum, rounded to a whole reward). Two measures side by side per group: the paper's, the first training
episode whose reward reached it (light bar; luck meets it: the random policy does on 1v1), and the sustained one,
the first episode from which ``options.sustain`` consecutive training episodes all reached it (dark bar). Left:
iterations executed up to and including that episode; right: the training time (compute + execution, or compute
only) up to then, minutes. Bars are means over the seeds that reached it (``k/n`` above), dots single seeds, a
hollow triangle a seed that never did, drawn at its whole budget (a lower bound). A warm-started run
(``algo.init_from``) counts its own cost only: the source run's pre-training is not added. One row per case.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from sim2real.analysis.groups import ALGO_ORDER, WARM_START_VALUE, RunGroup, primary_groups
from sim2real.analysis.measures import Reaching, reaching, target_reward
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.style import algo_colour, algo_name, backend_order, save_figure

#: the two measures: (label, alpha of the bar, horizontal offset of the bar from its group's centre)
MEASURES = (("first", 0.35, -0.19), ("sustained", 0.85, 0.19))


def compared_groups(groups: list[RunGroup]) -> list[RunGroup]:
    """The primary variant of every algo x case x backend, plus warm-started variants."""
    primary = primary_groups(groups)
    warm = [g for g in groups if g not in primary and all(v == WARM_START_VALUE for _, v in g.key.variant)]
    chosen = [
        g
        for g in primary + warm
        if any(r.optimal_reward is not None for r in g.runs) and any(len(r.train) for r in g.runs)
    ]
    return sorted(
        chosen, key=lambda g: (g.key.case, ALGO_ORDER.get(g.key.algo, 9), backend_order(g.key.backend), g.key.variant)
    )


def group_reaching(group: RunGroup, options: PlotOptions, sustain: int = 1) -> list[Reaching]:
    """Per run, when it first reached (``sustain`` = 1), or began ``sustain`` consecutive episodes at, its target."""
    return [
        reaching(run, target_reward(run, options.threshold), options.time_axis, sustain=sustain) for run in group.runs
    ]


def _bar_label(group: RunGroup) -> str:
    warm = "\nwarm-started" if any(v == WARM_START_VALUE for _, v in group.key.variant) else ""
    return f"{algo_name(group.key.algo)}\n{group.key.backend}{warm}"


def _spread(n: int) -> np.ndarray:
    """Horizontal offsets of ``n`` seed markers around their bar."""
    return np.linspace(-0.08, 0.08, n) if n > 1 else np.zeros(n)


def _draw_measure(ax: Axes, x: float, colour: str, alpha: float, runs: list[Reaching], metric: str) -> None:
    hits = [float(getattr(r, metric)) for r in runs if r.reached]
    misses = [float(getattr(r, f"budget_{metric}")) for r in runs if not r.reached]
    if hits:
        spread = np.std(hits) if len(hits) > 1 else 0.0
        ax.bar(x, np.mean(hits), 0.36, color=colour, alpha=alpha, yerr=[[min(spread, np.mean(hits))], [spread]],
               capsize=3)  # fmt: skip
    ax.scatter(x + _spread(len(hits)), hits, s=10, color="black", zorder=3)
    ax.scatter(x + _spread(len(misses)), misses, s=28, marker="^", facecolors="none", edgecolors=colour, zorder=3)
    top = max([*misses, *hits, np.mean(hits) + np.std(hits) if hits else 0.0])
    ax.annotate(f"{len(hits)}/{len(runs)}", (x, top), xytext=(0, 4), textcoords="offset points", ha="center",
                va="bottom", fontsize=8)  # fmt: skip


def _draw_metric(
    ax: Axes, groups: list[RunGroup], results: list[tuple[list[Reaching], list[Reaching]]], metric: str
) -> None:
    for x, (group, measured) in enumerate(zip(groups, results, strict=True)):
        for (_, alpha, offset), runs in zip(MEASURES, measured, strict=True):
            _draw_measure(ax, x + offset, algo_colour(group.key.algo), alpha, runs, metric)
    ax.set_xticks(range(len(groups)), [_bar_label(g) for g in groups], fontsize=9)
    ax.set_ylim(0, ax.get_ylim()[1] * 1.12)
    ax.grid(axis="x", visible=False)


def make_sim_vs_real(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``sim_vs_real``: one row per case, iterations (left) and minutes (right)."""
    chosen = compared_groups(groups)
    if not chosen:
        raise FigureSkipped("no training episodes with an oracle optimum")
    cases = sorted({g.key.case for g in chosen})
    width = max(7.0, 1.7 * max(sum(g.key.case == c for g in chosen) for c in cases))
    fig, axes = plt.subplots(len(cases), 2, figsize=(2 * width, 4.4 * len(cases)), squeeze=False)
    reach = "the optimum" if options.threshold == 1.0 else f"{options.threshold:g} x the optimum"
    for row, case in enumerate(cases):
        in_case = [g for g in chosen if g.key.case == case]
        results = [(group_reaching(g, options), group_reaching(g, options, options.sustain)) for g in in_case]
        _draw_metric(axes[row][0], in_case, results, "iterations")
        _draw_metric(axes[row][1], in_case, results, "minutes")
        axes[row][0].set_title(f"case {case}: iterations to {reach} (each run: its field's)")
        axes[row][1].set_title(f"case {case}: training time to reach it")
        axes[row][0].set_ylabel("iterations (moves)")
        axes[row][1].set_ylabel(options.time_label)
    handles = [
        Patch(color="0.4", alpha=MEASURES[0][1], label="first training episode at it (the paper's)"),
        Patch(color="0.4", alpha=MEASURES[1][1], label=f"first of {options.sustain} consecutive episodes at it"),
        Line2D([], [], marker="o", color="black", linestyle="", markersize=4, label="one seed"),
        Line2D([], [], marker="^", color="0.3", markerfacecolor="none", linestyle="", label="seed that never did"),
    ]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=4)
    fig.suptitle("Cost of reaching the optimum (bars: mean ± std over the seeds that reached it, k/n above)", y=1.0)
    fig.tight_layout()
    return save_figure(fig, options.out_dir, "sim_vs_real", options.formats)
