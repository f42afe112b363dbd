"""``sim_vs_real.png``: iterations and training time needed to reach a reward threshold, per algo x backend (Fig. 10).

The threshold is ``options.threshold`` x the oracle optimum of the case (default 1.0: the optimum itself; with
lower thresholds lucky exploratory episodes count, even the random policy's). A run "reaches" it at its
first training episode whose episodic reward is at least the threshold (the training episode stands in for the
paper's test run after that episode). Left: iterations executed up to and including that episode; right: the
training time (compute + execution, or compute only) up to then, minutes. Bars are means over the seeds that
reached the threshold; dots are single seeds; a hollow triangle marks a seed that never reached it, drawn at its
whole budget (a lower bound). A warm-started run (``algo.init_from``) counts its own cost only: the source run's
pre-training is not added. One row per case.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from sim2real.analysis.groups import ALGO_ORDER, WARM_START_VALUE, RunGroup, primary_groups
from sim2real.analysis.measures import Reaching, reaching
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.style import algo_colour, algo_name, backend_order, save_figure


def compared_groups(groups: list[RunGroup]) -> list[RunGroup]:
    """The primary variant of every algo x case x backend, plus warm-started variants."""
    primary = primary_groups(groups)
    warm = [g for g in groups if g not in primary and all(v == WARM_START_VALUE for _, v in g.key.variant)]
    chosen = [g for g in primary + warm if g.optimal_reward is not None and any(len(r.train) for r in g.runs)]
    return sorted(
        chosen, key=lambda g: (g.key.case, ALGO_ORDER.get(g.key.algo, 9), backend_order(g.key.backend), g.key.variant)
    )


def group_reaching(group: RunGroup, options: PlotOptions) -> list[Reaching]:
    """Per run, when it first reached ``threshold x optimum``."""
    threshold = options.threshold * float(group.optimal_reward or 0.0)
    return [reaching(run, threshold, options.time_axis) for run in group.runs]


def _bar_label(group: RunGroup) -> str:
    warm = "\nwarm-started" if any(v == WARM_START_VALUE for _, v in group.key.variant) else ""
    return f"{algo_name(group.key.algo)}\n{group.key.backend}{warm}"


def _spread(n: int) -> np.ndarray:
    """Horizontal offsets of ``n`` seed markers around their bar."""
    return np.linspace(-0.15, 0.15, n) if n > 1 else np.zeros(n)


def _draw_metric(ax, groups: list[RunGroup], results: list[list[Reaching]], metric: str) -> None:
    for x, (group, runs) in enumerate(zip(groups, results, strict=True)):
        colour = algo_colour(group.key.algo)
        hits = [getattr(r, metric) for r in runs if r.reached]
        misses = [getattr(r, f"budget_{metric}") for r in runs if not r.reached]
        if hits:
            ax.bar(
                x,
                np.mean(hits),
                0.65,
                color=colour,
                alpha=0.75,
                yerr=np.std(hits) if len(hits) > 1 else None,
                capsize=4,
            )
        ax.scatter(x + _spread(len(hits)), hits, s=14, color="black", zorder=3)
        ax.scatter(
            x + _spread(len(misses)),
            misses,
            s=36,
            marker="^",
            facecolors="none",
            edgecolors=colour,
            zorder=3,
        )
        top = max([*misses, *hits, np.mean(hits) + np.std(hits) if hits else 0.0])
        label = f"{len(hits)}/{len(runs)}"
        ax.annotate(label, (x, top), xytext=(0, 7), textcoords="offset points", ha="center", va="bottom", fontsize=9)
    ax.set_xticks(range(len(groups)), [_bar_label(g) for g in groups], fontsize=9)
    ax.set_ylim(0, ax.get_ylim()[1] * 1.1)
    ax.grid(axis="x", visible=False)


def make_sim_vs_real(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``sim_vs_real``: one row per case, iterations (left) and minutes (right)."""
    chosen = compared_groups(groups)
    if not chosen:
        raise FigureSkipped("no training episodes with an oracle optimum")
    cases = sorted({g.key.case for g in chosen})
    width = max(7.0, 1.5 * max(sum(g.key.case == c for g in chosen) for c in cases))
    fig, axes = plt.subplots(len(cases), 2, figsize=(2 * width, 4.2 * len(cases)), squeeze=False)
    for row, case in enumerate(cases):
        in_case = [g for g in chosen if g.key.case == case]
        results = [group_reaching(g, options) for g in in_case]
        _draw_metric(axes[row][0], in_case, results, "iterations")
        _draw_metric(axes[row][1], in_case, results, "minutes")
        optimum = float(in_case[0].optimal_reward or 0.0)
        threshold = (
            f"training reward ≥ optimum {optimum:g}"
            if options.threshold == 1.0
            else f"training reward ≥ {options.threshold * optimum:g} ({options.threshold:g} × optimum {optimum:g})"
        )
        axes[row][0].set_title(f"case {case}: iterations to {threshold}")
        axes[row][1].set_title(f"case {case}: training time to reach it")
        axes[row][0].set_ylabel("iterations (moves)")
        axes[row][1].set_ylabel(options.time_label)
    handles = [
        Line2D([], [], marker="o", color="black", linestyle="", markersize=4, label="one seed"),
        Line2D(
            [],
            [],
            marker="^",
            color="0.3",
            markerfacecolor="none",
            linestyle="",
            label="seed not reaching it (its budget)",
        ),
        Line2D([], [], color="0.3", linewidth=6, alpha=0.6, label="mean ± std over seeds that reached it (k/n above)"),
    ]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3)
    fig.tight_layout()
    return save_figure(fig, options.out_dir, "sim_vs_real", options.formats)
