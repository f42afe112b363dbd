"""``transfer_paths.png``: where the transferred and the real-only policies go on a drawn field, per gap level.

One row per gap level, one column per case, each panel the field of the lowest seed the study ran (``field.json``
drawn as in :mod:`.trajectories`: obstacles and enemies where they are, the map's where they differ as dashed
outlines, a missing map obstacle red dashed, unknown boxes hatched brown). Per algorithm (colour), the greedy path
of the first test episode of the zero-shot policy (dotted: the simulator's policy on this field) and of the
real-only policy (solid: trained on this field, its full budget), ground truth, start ★, end ■. The legend gives
each path's test reward by the detector and by ground truth: a zero-shot policy that goes where both enemies are
visible and earns nothing there is a policy fooled by what the detector counts.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from sim2real.analysis.groups import ALGO_ORDER
from sim2real.analysis.measures import run_gap
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.runs import Run
from sim2real.analysis.style import algo_colour, algo_name, save_figure
from sim2real.analysis.trajectories import _draw_path, draw_arena, gap_active, greedy_path, world_of
from sim2real.analysis.transfer import gap_levels, run_mode

#: mode -> (line style, name in the legend)
PATH_MODES = {"zero_shot": (":", "zero-shot"), "none": ("-", "real only")}


def _chosen(runs: list[Run]) -> dict[tuple[str, str, str, str], Run]:
    """(case, gap, algo, mode) -> the run drawn: the lowest seed, real only at its largest budget."""
    seed = min(r.seed for r in runs)
    chosen: dict[tuple[str, str, str, str], Run] = {}
    for run in sorted(runs, key=lambda r: -len(r.train)):
        key = (run.case, run_gap(run), run.algo, run_mode(run))
        if run.seed == seed and key[3] in PATH_MODES and key not in chosen and greedy_path(run) is not None:
            chosen[key] = run
    return chosen


def _panel(ax, runs: dict[tuple[str, str], Run]) -> None:
    first = next(iter(runs.values()))
    world = world_of(first)
    draw_arena(ax, world, first.field_record if gap_active(first) else None)
    ordered = sorted(runs.items(), key=lambda kv: (ALGO_ORDER.get(kv[0][0], 9), list(PATH_MODES).index(kv[0][1])))
    for i, ((algo, mode), run) in enumerate(ordered):
        points, reward = greedy_path(run) or (np.zeros((1, 2)), 0.0)
        first_test = run.test.iloc[0] if len(run.test) else None
        truth = first_test["true_reward"] if first_test is not None else float("nan")
        style, name = PATH_MODES[mode]
        label = f"{algo_name(algo)} {name}: {reward:g} / {truth:g}"
        _draw_path(ax, points, algo_colour(algo), style, label, 0.06 * (i - (len(ordered) - 1) / 2))
    gap = run_gap(first)
    ax.set_title(f"case {first.case}, gap {gap}, field of seed {first.seed}", fontsize=10)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, fontsize=7.5, title_fontsize=7.5,
              title="first test episode, reward: detector / ground truth")  # fmt: skip


def make_transfer_paths(runs: list[Run], options: PlotOptions) -> list[Path]:
    """Write ``transfer_paths`` from the target-side runs (:func:`.transfer.target_runs`)."""
    chosen = _chosen(runs)
    if not chosen:
        raise FigureSkipped("no zero-shot or real-only test episode with steps")
    cases = sorted({key[0] for key in chosen})
    levels = gap_levels([key[1] for key in chosen])
    fig, axes = plt.subplots(len(levels), len(cases), figsize=(6.4 * len(cases), 4.9 * len(levels)), squeeze=False)
    for row, gap in zip(axes, levels, strict=True):
        for ax, case in zip(row, cases, strict=True):
            here = {(a, m): run for (c, g, a, m), run in chosen.items() if (c, g) == (case, gap)}
            if here:
                _panel(ax, here)
            else:
                ax.set_axis_off()
    fig.suptitle("Greedy paths on the drawn fields: zero-shot (dotted) and real only (solid); start ★, end ■", y=1.0)
    fig.tight_layout(h_pad=2.5)
    return save_figure(fig, options.out_dir, "transfer_paths", options.formats)
