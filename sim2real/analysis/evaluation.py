"""``test_rewards.png``: mean test episodic reward per algorithm and case, the detector's and ground truth's (Fig. 9).

The test episodes are the greedy evaluations the runner does after training (``phase == test``). Each run's test
rewards are averaged; the bar is the mean of those over the group's seeds, the error bar their standard deviation
(ddof 1), clipped to the possible rewards (0 to the iterations of an episode). Bars are the detector's reward (what
the learner is paid); a black diamond on each bar marks the mean **ground-truth** reward (iterations whose truly
visible count equals the target; absent without ground truth). One panel per arena backend (its cases side by
side, on one reward scale from 0) and one per Gymnasium task (its own scale: Pendulum's returns are negative); the
dotted black segment over each case is the optimum of the runs' fields (:func:`.measures.reference_line`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from sim2real.analysis.groups import ALGO_ORDER, RunGroup, primary_groups
from sim2real.analysis.measures import reference_line
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.style import algo_colour, algo_name, backend_name, backend_order, save_figure
from sim2real.envs.gym_task import GYM_BACKEND


def run_test_means(group: RunGroup, column: str = "reward") -> np.ndarray:
    """Each run's mean test reward (``column``: ``reward``, the detector's, or ``true_reward``); runs without
    test episodes or without that column's values are left out."""
    means = [run.test[column].mean() for run in group.runs if len(run.test)]
    return np.array([m for m in means if np.isfinite(m)], dtype=float)


def mean_and_std(values: np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation (0 for a single value)."""
    return float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def _possible(group: RunGroup) -> tuple[float, float]:
    """The possible test rewards of an arena group: 0 to the most iterations of a test episode; unbounded else."""
    if group.key.backend == GYM_BACKEND:
        return -np.inf, np.inf
    return 0.0, float(max(run.test["n_iterations"].max() for run in group.runs if len(run.test)))


def _draw_bar(ax, x: float, width: float, group: RunGroup) -> None:
    mean, std = mean_and_std(run_test_means(group))
    low, high = _possible(group)
    error = [[mean - max(low, mean - std)], [min(high, mean + std) - mean]]  # clipped to the possible rewards
    ax.bar(x, mean, width * 0.9, yerr=error, capsize=4, color=algo_colour(group.key.algo), alpha=0.85)
    inside = mean >= 1.0  # the value inside a tall enough bar, else just past its end
    y, colour = (mean / 2, "white") if inside else (mean + 0.1 if mean >= 0 else mean, "black")
    va = "center" if inside else ("bottom" if mean >= 0 else "top")
    ax.text(x + width * 0.12, y, f"{mean:.1f}", ha="left", va=va, fontsize=9, color=colour)
    truth = run_test_means(group, "true_reward")
    if len(truth):
        ax.plot(x, float(np.mean(truth)), marker="D", color="black", markersize=6, linestyle="", zorder=5)


def _draw_panel(ax, groups: list[RunGroup], cases: list[str], algos: list[str]) -> None:
    width = 0.8 / len(algos)
    for c, case in enumerate(cases):
        in_case = {g.key.algo: g for g in groups if g.key.case == case}
        for a, algo in enumerate(algos):
            if algo in in_case:
                _draw_bar(ax, c - 0.4 + width * (a + 0.5), width, in_case[algo])
        reference = reference_line([run for g in in_case.values() for run in g.runs])
        if reference is not None:
            ax.hlines(reference[0], c - 0.45, c + 0.45, colors="black", linestyles=":", linewidth=1.5, zorder=4)
    ax.set_xticks(range(len(cases)), [f"case {c}" for c in cases])
    ax.set_xlim(-0.6, len(cases) - 0.4)
    ax.set_ylabel("test episodic reward")
    backend = groups[0].key.backend
    ax.set_title(f"task {cases[0]}" if backend == GYM_BACKEND else backend_name(backend))
    ax.grid(axis="x", visible=False)


def _panels(groups: list[RunGroup]) -> list[tuple[str, list[str]]]:
    """(backend, cases) per panel: every arena backend with all arena cases, then one panel per Gymnasium task."""
    arena = [g for g in groups if g.key.backend != GYM_BACKEND]
    cases = sorted({g.key.case for g in arena})
    panels = [(b, cases) for b in sorted({g.key.backend for g in arena}, key=backend_order)]
    return panels + [(GYM_BACKEND, [t]) for t in sorted({g.key.case for g in groups if g.key.backend == GYM_BACKEND})]


def make_test_rewards(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``test_rewards`` from the groups with test episodes."""
    chosen = [g for g in primary_groups(groups) if len(run_test_means(g))]
    if not chosen:
        raise FigureSkipped("no test episodes (phase == test) in any run")
    panels = _panels(chosen)
    algos = sorted({g.key.algo for g in chosen}, key=lambda a: (ALGO_ORDER.get(a, 9), a))
    width = 2.2 + 2.6 * sum(len(cases) for _, cases in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 4.4), squeeze=False)
    for ax, (backend, cases) in zip(axes[0], panels, strict=True):
        _draw_panel(ax, [g for g in chosen if g.key.backend == backend and g.key.case in cases], cases, algos)
    arena_axes = [ax for ax, (backend, _) in zip(axes[0], panels, strict=True) if backend != GYM_BACKEND]
    top = max((ax.get_ylim()[1] for ax in arena_axes), default=0.0)
    for ax in arena_axes:  # the arena's panels share one scale from 0
        ax.set_ylim(0, top * 1.08)
    handles: list[Artist] = [Patch(color=algo_colour(a), label=f"{algo_name(a)}: the detector's reward") for a in algos]
    if any(len(run_test_means(g, "true_reward")) for g in chosen):
        handles.append(Line2D([], [], marker="D", color="black", linestyle="", label="ground-truth reward"))
    handles.append(Line2D([], [], color="black", linestyle=":", label="optimum of the runs' fields"))
    n_seeds = sorted({len(run_test_means(g)) for g in chosen})
    fig.suptitle(f"Test episodic reward of the final greedy policy (mean ± std over {_count(n_seeds)} seeds)")
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=len(handles))
    fig.tight_layout()
    return save_figure(fig, options.out_dir, "test_rewards", options.formats)


def _count(values: list[int]) -> str:
    return str(values[0]) if len(values) == 1 else f"{values[0]}-{values[-1]}"
