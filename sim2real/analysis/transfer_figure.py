"""``transfer.png``: each way of training for the real robot against the reality gap, and its tables (and
``transfer_paths.png``, :mod:`.transfer_paths`).

One row per case x algorithm; x = the gap level (none, mild, strong, then the strong preset one family at a time).
Columns:

1. the ground-truth test reward of the final greedy policy (iterations whose truly visible count equals the
   target), with the fields' ground-truth optimum (black dash, mean over the fields);
2. the detector's test reward (what the learner is paid), with the fields' expected optimum;
3. target episodes to the sustained optimum: the first of ``sustain`` consecutive training episodes whose reward
   reached the field's optimum (zero-shot: 0 when ``sustain`` consecutive test episodes did);
4. the minutes to it, compute + execution, the simulator's training included (fine-tune, zero-shot).

Points are means over the seeds (panels 3-4: over the seeds that got there, hollow at the mean budget when none
did), whiskers the range over those seeds (min to max), so nothing is drawn outside the possible values. The
count of seeds that got there (``k/n``) is written in a row per series at the top of panels 3-4. Colour and
marker = mode (and target budget: real only at the fine-tune's budget is its own series).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, TypeAlias

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
from matplotlib.transforms import blended_transform_factory

from sim2real.analysis.groups import ALGO_ORDER, RunGroup
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.style import algo_name, save_figure
from sim2real.analysis.summary import markdown_table
from sim2real.analysis.transfer import (
    MODE_NAMES,
    MODES,
    detection_rows,
    gap_levels,
    summary_rows,
    target_runs,
    transfer_table,
)
from sim2real.analysis.transfer_paths import make_transfer_paths
from sim2real.analysis.transfer_tests import paired_tests_from_table

LineStyle: TypeAlias = Literal["-", "--", "-.", ":"]
#: (mode, short budget?) -> (colour, marker, line style)
SERIES_STYLE: dict[tuple[str, bool], tuple[str, str, LineStyle]] = {
    ("none", False): ("#2ca02c", "o", "-"),
    ("none", True): ("#98df8a", "o", "-."),
    ("finetune", False): ("#ff7f0e", "s", "--"),
    ("zero_shot", False): ("#9467bd", "^", ":"),
}
Series = tuple[str, int]  #: (mode, target training episodes)


def _series(part: pd.DataFrame) -> list[Series]:
    keys = {(str(m), int(b)) for m, b in zip(part["mode"], part["train_episodes"], strict=True)}
    return sorted(keys, key=lambda k: (MODES.index(k[0]), -k[1]))


def _style(series: Series, all_series: list[Series]) -> tuple[str, str, LineStyle]:
    mode, budget = series
    full = max(b for m, b in all_series if m == mode)
    return SERIES_STYLE.get((mode, mode == "none" and budget < full), ("0.4", "D", "-"))


def gap_label(gap: str) -> str:
    """Tick label of a gap level: the one-family presets as ``map only`` and so on."""
    return f"{gap.removeprefix('strong_')} only" if gap.startswith("strong_") else gap


def _points(ax: Axes, xs: list[float], values: list[list[float]], colour: str, marker: str, style: LineStyle) -> None:
    """Means with min-max whiskers at ``xs`` (a list of values per x); a line joins the means."""
    means = [float(np.mean(v)) for v in values]
    low = [m - min(v) for m, v in zip(means, values, strict=True)]
    high = [max(v) - m for m, v in zip(means, values, strict=True)]
    ax.errorbar(xs, means, yerr=[low, high], color=colour, marker=marker, linestyle=style, capsize=2.5,
                markersize=5, linewidth=1.1)  # fmt: skip


def _offset(index: int, count: int) -> float:
    return 0.09 * (index - (count - 1) / 2)


def _draw_reward(ax: Axes, part: pd.DataFrame, levels: list[str], column: str, optimum: str) -> None:
    series = _series(part)
    for s, key in enumerate(series):
        colour, marker, style = _style(key, series)
        rows = part[(part["mode"] == key[0]) & (part["train_episodes"] == key[1])]
        xs, values = [], []
        for x, gap in enumerate(levels):
            here = rows.loc[rows["gap"] == gap, column].dropna()
            if len(here):
                xs.append(x + _offset(s, len(series)))
                values.append(here.tolist())
        if xs:
            _points(ax, xs, values, colour, marker, style)
    for x, gap in enumerate(levels):
        reference = part.loc[part["gap"] == gap, optimum].dropna()
        if len(reference):
            ax.hlines(float(reference.mean()), x - 0.4, x + 0.4, colors="black", linestyles="--", linewidth=1.2)
    ax.set_ylim(0, max(10.0, float(np.nanmax(part[column].to_numpy(dtype=float), initial=0.0))) * 1.04)


def _draw_cost(ax: Axes, part: pd.DataFrame, levels: list[str], column: str) -> None:
    series = _series(part)
    counts = blended_transform_factory(ax.transData, ax.transAxes)
    for s, key in enumerate(series):
        colour, marker, style = _style(key, series)
        rows = part[(part["mode"] == key[0]) & (part["train_episodes"] == key[1])]
        xs, values = [], []
        for x, gap in enumerate(levels):
            here = rows[rows["gap"] == gap]
            if here.empty:
                continue
            hits = here[column].dropna()
            offset = x + _offset(s, len(series))
            if len(hits):
                xs.append(offset)
                values.append(hits.tolist())
            else:
                budget = here["budget_minutes" if "minutes" in column else "train_episodes"].mean()
                ax.plot(offset, budget, marker=marker, markerfacecolor="none", color=colour, linestyle="none")
            ax.text(x, 0.97 - 0.055 * s, f"{len(hits)}/{len(here)}", transform=counts, ha="center", va="top",
                    fontsize=7, color=colour)  # fmt: skip
        if xs:
            _points(ax, xs, values, colour, marker, style)


def _headroom(ax: Axes, low: float, data_top: float, rows: int) -> None:
    """Limits ``low`` to a top that leaves the upper band (``rows`` count lines) free, in the axis's own scale."""
    scale = ax.yaxis.get_transform()
    a, b = scale.transform([low, max(data_top, low * 1.01 + 1e-9)])
    free = min(0.45, 0.06 * rows + 0.04)
    ax.set_ylim(low, float(scale.inverted().transform([a + (b - a) / (1 - free)])[0]))


def _cost_axes(axes: tuple[Axes, Axes], part: pd.DataFrame) -> None:
    episodes, minutes = axes
    rows = len(_series(part))
    episodes.set_yscale("symlog", linthresh=1.0)
    top = float(np.nanmax(np.r_[part["sustained_episodes"].to_numpy(dtype=float), part["train_episodes"], 1.0]))
    _headroom(episodes, -0.3, top * 1.3, rows)
    minutes.set_yscale("log")
    spent = np.r_[part["sustained_minutes"].to_numpy(dtype=float), part["budget_minutes"].to_numpy(dtype=float)]
    spent = spent[np.isfinite(spent) & (spent > 0)]
    if spent.size:
        _headroom(minutes, float(spent.min()) / 1.6, float(spent.max()) * 1.6, rows)
    minutes.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    for ax in axes:
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())


def _legend_label(mode: str, short: bool, budgets: dict[str, int]) -> str:
    """``real only (Deep PILCO 20, DQL 300 target episodes)``: one entry per style, each algorithm's budget named
    (a style means the same for every algorithm: its full budget, or real only at the fine-tune's)."""
    name = "real only at the fine-tune's budget" if short else MODE_NAMES[mode]
    if mode == "zero_shot":
        return name
    per_algo = ", ".join(f"{algo_name(a)} {b}" for a, b in budgets.items())
    return f"{name} ({per_algo} target episodes)"


def _legend(outcomes: pd.DataFrame, sustain: int) -> list[Line2D]:
    styles: dict[tuple[str, bool], dict[str, int]] = {}  # the rows' styles, each algorithm's budget drawn in it
    for algo in sorted(outcomes["algo"].unique(), key=lambda a: (ALGO_ORDER.get(a, 9), a)):
        series = _series(outcomes[outcomes["algo"] == algo])
        for mode, budget in series:
            full = max(b for m, b in series if m == mode)
            styles.setdefault((mode, mode == "none" and budget < full), {})[algo] = budget
    handles = []
    for (mode, short), budgets in sorted(styles.items(), key=lambda kv: (MODES.index(kv[0][0]), kv[0][1])):
        colour, marker, style = SERIES_STYLE.get((mode, short), ("0.4", "D", "-"))
        label = _legend_label(mode, short, budgets)
        handles.append(Line2D([], [], color=colour, marker=marker, linestyle=style, label=label))
    handles += [
        Line2D([], [], color="black", linestyle="--", label="the fields' optimum of that reward (mean)"),
        Line2D([], [], color="0.3", marker="o", markerfacecolor="none", linestyle="none",
               label=f"no seed had {sustain} consecutive episodes at the optimum (mean budget)"),
    ]  # fmt: skip
    return handles


def draw_transfer(outcomes: pd.DataFrame, options: PlotOptions, backend: str) -> list[Path]:
    """Draw ``transfer`` from the per-run outcomes (:func:`.transfer.transfer_table`)."""
    levels = gap_levels(outcomes["gap"])
    rows = sorted({(c, a) for c, a in zip(outcomes["case"], outcomes["algo"], strict=True)},
                  key=lambda k: (k[0], ALGO_ORDER.get(k[1], 9), k[1]))  # fmt: skip
    fig, axes = plt.subplots(len(rows), 4, figsize=(4.4 * 4 + 0.4 * len(levels), 3.7 * len(rows)), squeeze=False)
    what = "compute + execution" if options.time_axis == "total" else "compute"
    for row, (case, algo) in zip(axes, rows, strict=True):
        part = outcomes[(outcomes["case"] == case) & (outcomes["algo"] == algo)]
        _draw_reward(row[0], part, levels, "test_true_reward", "true_optimum")
        _draw_reward(row[1], part, levels, "test_reward", "expected_optimum")
        _draw_cost(row[2], part, levels, "sustained_episodes")
        _draw_cost(row[3], part, levels, "sustained_minutes")
        _cost_axes((row[2], row[3]), part)
        name = f"{case}, {algo_name(algo)}"
        titles = (f"{name}: test reward, ground truth", f"{name}: test reward, the detector's",
                  f"{name}: {backend} episodes to the optimum", f"{name}: minutes to it")  # fmt: skip
        labels = (f"test reward on {backend}", f"test reward on {backend}", f"training episodes on {backend}",
                  f"minutes ({what},\nthe sim training included)")  # fmt: skip
        for ax, title, label in zip(row, titles, labels, strict=True):
            ax.set_title(title, fontsize=10.5)
            ax.set_ylabel(label, fontsize=9.5)
            ax.set_xticks(range(len(levels)), [gap_label(g) for g in levels], fontsize=8.5, rotation=35, ha="right")
            ax.set_xlim(-0.5, len(levels) - 0.5)
            if "strong" in levels and any(g.startswith("strong_") for g in levels):
                ax.axvline(levels.index("strong") + 0.5, color="0.6", linewidth=0.8, linestyle=":")
    fig.legend(handles=_legend(outcomes, options.sustain), loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3)
    fig.suptitle(f"Sim-to-real transfer against the reality gap: mean over seeds, whiskers the range over them; "
                 f"'optimum' = {options.sustain} consecutive training episodes at the field's optimum (k/n: seeds "
                 "that got there)", y=1.0, fontsize=11.5)  # fmt: skip
    fig.tight_layout(w_pad=1.5)
    return save_figure(fig, options.out_dir, "transfer", options.formats)


def make_transfer(groups: list[RunGroup], options: PlotOptions, warn: list[str]) -> list[Path]:
    """Write ``transfer``, ``transfer_paths`` and the transfer tables (:func:`write_transfer_tables`)."""
    runs = target_runs(groups)
    if not runs:
        raise FigureSkipped("no fine-tune or zero-shot runs (transfer.mode) to compare")
    outcomes = transfer_table(groups, options, warn)
    paths = draw_transfer(outcomes, options, runs[0].backend)
    try:
        paths += make_transfer_paths(runs, options)
    except FigureSkipped as why:
        warn.append(f"transfer_paths skipped: {why}")
    return paths + write_transfer_tables(outcomes, options.out_dir, options.sustain)


def write_transfer_tables(outcomes: pd.DataFrame, out_dir: Path, sustain: int) -> list[Path]:
    """``transfer_outcomes.csv``, ``transfer_summary.csv``, ``transfer_detection.csv``, ``transfer_tests.csv``
    and ``transfer_summary.md`` (the tables) in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = {
        "outcomes": outcomes,
        "summary": summary_rows(outcomes),
        "detection": detection_rows(outcomes),
        "tests": paired_tests_from_table(outcomes),
    }
    paths = []
    for name, table in tables.items():
        paths.append(out_dir / f"transfer_{name}.csv")
        table.to_csv(paths[-1], index=False, lineterminator="\n")
    md = out_dir / "transfer_summary.md"
    md.write_text(
        "# Transfer summary\n\n"
        "Per case x algorithm x mode x target budget x gap level. Test rewards: mean ± std over the runs (each the mean"
        " of its test episodes), by the detector's count and by ground truth. Reached: runs whose training reward"
        f" reached the field's optimum (`target`); sustained: the first of {sustain} consecutive episodes at it.\n\n"
        + markdown_table(tables["summary"])
        + "\n\n## The detector per gap level (every iteration of every run on the target)\n\n"
        + markdown_table(tables["detection"])
        + "\n\n## Paired tests (one-sided Wilcoxon signed-rank, exact, pairs = case x seed; Holm per metric)\n\n"
        + markdown_table(tables["tests"])
        + "\n"
    )
    return [*paths, md]
