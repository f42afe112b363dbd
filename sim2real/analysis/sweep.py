"""``lr_sweep.png``: training reward per learning rate (the paper's Fig. 8).

A panel for every algorithm x case x backend x learning-rate key (a swept key whose last part contains ``lr``,
such as ``algo.lr``) with at least two values. One curve per value, mean over seeds with its 95 % band, drawn
like :mod:`sim2real.analysis.curves` (rolling mean for DQL); the runs' optimum is the dotted black line.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib import colormaps
from matplotlib.ticker import MaxNLocator

from sim2real.analysis.curves import draw_reward_vs_episodes
from sim2real.analysis.groups import RunGroup
from sim2real.analysis.measures import reference_line
from sim2real.analysis.options import ROLLING_ALGOS, FigureSkipped, PlotOptions
from sim2real.analysis.style import algo_name, backend_name, save_figure


def is_lr_key(key: str) -> bool:
    """``algo.lr``, ``algo.policy_lr``, ``algo.model_lr``: keys whose last part names a learning rate."""
    return "lr" in key.rsplit(".", 1)[-1].split("_")


def sweep_panels(groups: list[RunGroup]) -> dict[tuple[str, str, str, str], list[tuple[float, RunGroup]]]:
    """(algo, case, backend, lr key) -> [(value, group)] sorted by value, for keys with two values or more."""
    panels: dict[tuple[str, str, str, str], list[tuple[float, RunGroup]]] = defaultdict(list)
    for group in groups:
        other = tuple((k, v) for k, v in group.key.variant if not is_lr_key(k))
        for key, value in group.key.variant:
            if is_lr_key(key) and not other:
                panels[(group.key.algo, group.key.case, group.key.backend, key)].append((float(value), group))
    return {slot: sorted(lines, key=lambda p: p[0]) for slot, lines in panels.items() if len(lines) >= 2}


def make_lr_sweep(groups: list[RunGroup], options: PlotOptions) -> list[Path]:
    """Write ``lr_sweep`` when some learning rate was swept."""
    panels = sweep_panels(groups)
    if not panels:
        raise FigureSkipped("no learning-rate key (e.g. algo.lr) took two or more values in overrides.yaml")
    fig, axes = plt.subplots(1, len(panels), figsize=(6.8 * len(panels), 4.6), squeeze=False, sharey=True)
    for ax, ((algo, case, backend, key), lines) in zip(axes[0], sorted(panels.items()), strict=True):
        colours = colormaps["viridis"].resampled(max(len(lines), 2) + 1)
        for i, (value, group) in enumerate(lines):
            label = f"{key.rsplit('.', 1)[-1]} = {value:g} ({len(group.runs)} seed(s))"
            draw_reward_vs_episodes(ax, group, options, label, colours(i))
        reference = reference_line([run for _, group in lines for run in group.runs])
        if reference is not None:
            ax.axhline(reference[0], color="black", linestyle=":", linewidth=1.3, label=reference[1])
        smoothing = f", rolling mean of {options.window}" if algo in ROLLING_ALGOS and options.window > 1 else ""
        ax.set_title(f"{algo_name(algo)}, case {case}, {backend_name(backend)}{smoothing}")
        ax.set_xlabel("training episode")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("training episodic reward")
        ax.legend(loc="upper left", framealpha=0.9)
    fig.suptitle("Learning-rate sweep (mean over seeds, 95 % band; thin: raw mean)")
    fig.tight_layout()
    return save_figure(fig, options.out_dir, "lr_sweep", options.formats)
