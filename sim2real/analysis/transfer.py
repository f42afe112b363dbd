"""``transfer.png``: what each way of training costs on the real-robot stand-in, against the reality gap.

Runs on the *target* backend (the backend of the fine-tune and zero-shot runs, e.g. ``twin``), per mode:

- **real only**: trained on the target from scratch (``transfer.mode=none``);
- **fine-tune**: the final agent of a simulator run, trained further on the target (``transfer.mode=finetune``);
- **zero-shot**: that agent only tested on the target (``transfer.mode=zero_shot``, ``sim2real-eval``).

One row per case, x = the gap level (``backend.gap.name``: none, mild, strong, then others). Columns:

1. target episodes to the optimum: training episodes on the target up to and including the first whose reward is
   at least the target reward, ``--threshold`` x the field's optimum rounded to a whole reward (zero-shot: 0
   when the median of its test episodes reaches it). The optimum is the field's **expected** optimum
   (``field.json``: the best policy's mean reward under the field's noise), else the logged noise-free
   ``optimal_reward``. Rounded, because episode rewards are whole numbers: with no gap both cases give 8, the
   nominal optimum.
2. minutes to it, compute + execution, *the simulator's training included* (fine-tune and zero-shot add the
   whole training time of their source run; ``--time-axis compute`` counts compute only).
3. the mean test reward of the final greedy policy on the target, with the expected optimum (dashed black).

Points: mean over the seeds that reached it, whiskers their range (min to max: the costs are skewed and drawn on
log axes), ``k/n`` seeds beside each point (hollow markers: no seed reached it, drawn at the mean budget, a lower
bound); test rewards: mean and standard deviation over the seeds. Colour = algorithm, marker and line style =
mode.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, TypeAlias

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from sim2real.analysis.groups import ALGO_ORDER, RunGroup, config_value
from sim2real.analysis.measures import cumulative_minutes, episode_seconds
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.runs import Run, RunSkipped, load_run
from sim2real.analysis.stats import first_reaching
from sim2real.analysis.style import algo_colour, algo_name, save_figure
from sim2real.experiment.runformat.layout import FIELD_RECORD, TRANSFER_RECORD

MODES = ("none", "finetune", "zero_shot")
MODE_NAMES = {"none": "real only", "finetune": "fine-tune (sim, then target)", "zero_shot": "zero-shot (sim policy)"}
LineStyle: TypeAlias = Literal["-", "--", ":"]
#: transfer mode -> (marker, line style) of its points and lines
MODE_STYLE: dict[str, tuple[str, LineStyle]] = {"none": ("o", "-"), "finetune": ("s", "--"), "zero_shot": ("^", ":")}
GAP_ORDER = ("none", "mild", "strong")


@dataclass(frozen=True)
class TransferOutcome:
    """One target-side run, measured.

    Attributes:
        algo, case, gap, mode, seed: what it is.
        target: the reward to reach: threshold x optimum, rounded to a whole reward.
        episodes: target training episodes to reach it (None: never).
        minutes: training minutes to reach it, the source's included (None: never).
        budget_episodes, budget_minutes: what the run spent in all (the source's minutes included).
        test_reward: mean test reward of its final greedy policy (NaN without tests).
        expected_optimum: the optimum the target is a fraction of.
    """

    algo: str
    case: str
    gap: str
    mode: str
    seed: int
    target: float
    episodes: int | None
    minutes: float | None
    budget_episodes: int
    budget_minutes: float
    test_reward: float
    expected_optimum: float


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def run_mode(run: Run) -> str:
    """``transfer.mode`` of a run (``none`` for runs from before transfers existed)."""
    value = config_value(run.config, "transfer.mode")
    return str(value) if value in MODES else "none"


def run_gap(run: Run) -> str:
    """``backend.gap.name`` of a run (``none`` without a gap block)."""
    value = config_value(run.config, "backend.gap.name")
    return "none" if value is None else str(value)


def expected_optimum(run: Run) -> float:
    """The optimum a run on a simulated field is measured against: ``field.json``'s expected optimum, else the
    logged noise-free optimum."""
    record = _read_json(run.path / FIELD_RECORD) or {}
    value = record.get("expected_optimum")
    return float(value) if isinstance(value, int | float) else float(run.optimal_reward or np.nan)


class SourceCosts:
    """Training minutes of source runs, found among the plotted runs or read from disk (cached)."""

    def __init__(self, runs: list[Run], options: PlotOptions, warn: list[str]) -> None:
        self._runs = {run.path.resolve(): run for run in runs}
        self._options, self._warn = options, warn
        self._minutes: dict[Path, float] = {}

    def minutes(self, run: Run) -> float:
        """Training minutes of the run ``run`` started from (0 with a warning when it cannot be read)."""
        record = _read_json(run.path / TRANSFER_RECORD) or {}
        source = Path(str(record.get("source_run", config_value(run.config, "transfer.source") or ""))).resolve()
        if source not in self._minutes:
            found = self._runs.get(source)
            if found is None:
                try:
                    found = load_run(source, self._warn)
                except RunSkipped as err:
                    self._warn.append(f"transfer: source of {run.path} unreadable, its cost is left out ({err})")
            total = float(episode_seconds(found, self._options.time_axis).sum()) / 60.0 if found else 0.0
            self._minutes[source] = total
        return self._minutes[source]


def measure(run: Run, costs: SourceCosts, options: PlotOptions) -> TransferOutcome:
    """The cost and result of one target-side run (see the module docstring)."""
    mode, optimum = run_mode(run), expected_optimum(run)
    target = float(np.floor(options.threshold * optimum + 0.5))  # a whole reward
    source_minutes = costs.minutes(run) if mode != "none" else 0.0
    tests = run.test["reward"].to_numpy(dtype=float)
    test_reward = float(np.mean(tests)) if len(tests) else float("nan")
    train = run.train
    minutes = cumulative_minutes(run, options.time_axis) + source_minutes
    budget = (len(train), float(minutes[-1]) if len(train) else source_minutes)
    if mode == "zero_shot":
        reached = bool(len(tests)) and float(np.median(tests)) >= target - 1e-9
        episodes, spent = (0, source_minutes) if reached else (None, None)
    else:
        index = first_reaching(train["reward"].to_numpy(dtype=float), target)
        episodes, spent = (None, None) if index is None else (index + 1, float(minutes[index]))
    return TransferOutcome(
        run.algo, run.case, run_gap(run), mode, run.seed, target, episodes, spent, *budget, test_reward, optimum
    )


def target_runs(groups: list[RunGroup]) -> list[Run]:
    """Runs of the transfer's target backend(s): fine-tune and zero-shot runs and real-only runs beside them."""
    runs = [run for group in groups for run in group.runs]
    targets = {run.backend for run in runs if run_mode(run) != "none"}
    return [run for run in runs if run.backend in targets]


def _gap_levels(outcomes: list[TransferOutcome]) -> list[str]:
    levels = {o.gap for o in outcomes}
    return [g for g in GAP_ORDER if g in levels] + sorted(levels - set(GAP_ORDER))


def _series(outcomes: list[TransferOutcome]) -> dict[tuple[str, str], list[TransferOutcome]]:
    series: dict[tuple[str, str], list[TransferOutcome]] = defaultdict(list)
    for outcome in outcomes:
        series[(outcome.algo, outcome.mode)].append(outcome)
    order = sorted(series, key=lambda k: (ALGO_ORDER.get(k[0], 9), k[0], MODES.index(k[1])))
    return {key: series[key] for key in order}


def _draw_cost(ax: Axes, outcomes: list[TransferOutcome], levels: list[str], metric: str) -> None:
    """Mean over the seeds that reached the target with their range (whiskers), per gap level; ``k/n`` beside."""
    series = _series(outcomes)
    for s, ((algo, mode), items) in enumerate(series.items()):
        marker, style = MODE_STYLE[mode]
        colour = algo_colour(algo)
        xs, ys = [], []
        for x, level in enumerate(levels):
            here = [o for o in items if o.gap == level]
            if not here:
                continue
            hits = [getattr(o, metric) for o in here if getattr(o, metric) is not None]
            offset = x + 0.07 * (s - (len(series) - 1) / 2)
            if hits:
                mean = float(np.mean(hits))
                spread = [[mean - min(hits)], [max(hits) - mean]]  # the range: valid on log axes, never below 0
                ax.errorbar(offset, mean, yerr=spread, color=colour, marker=marker, capsize=3, markersize=6,
                            linestyle="none")  # fmt: skip
                xs.append(offset)
                ys.append(mean)
            else:
                budget = float(np.mean([getattr(o, f"budget_{metric}") for o in here]))
                ax.plot(offset, budget, marker=marker, markerfacecolor="none", color=colour, linestyle="none")
            top = float(np.mean(hits)) if hits else float(np.mean([getattr(o, f"budget_{metric}") for o in here]))
            ax.annotate(f"{len(hits)}/{len(here)}", (offset, top), xytext=(4, 3), textcoords="offset points",
                        fontsize=7, color=colour)  # fmt: skip
        ax.plot(xs, ys, color=colour, linestyle=style, linewidth=1.2)


def _draw_test(ax: Axes, outcomes: list[TransferOutcome], levels: list[str]) -> None:
    series = _series(outcomes)
    for s, ((algo, mode), items) in enumerate(series.items()):
        marker, style = MODE_STYLE[mode]
        xs, means, stds = [], [], []
        for x, level in enumerate(levels):
            values = [o.test_reward for o in items if o.gap == level and np.isfinite(o.test_reward)]
            if values:
                xs.append(x + 0.07 * (s - (len(series) - 1) / 2))
                means.append(float(np.mean(values)))
                stds.append(float(np.std(values)) if len(values) > 1 else 0.0)
        ax.errorbar(xs, means, yerr=stds, color=algo_colour(algo), marker=marker, linestyle=style, capsize=3)
    optimum = [np.mean([o.expected_optimum for o in outcomes if o.gap == level]) for level in levels]
    ax.plot(range(len(levels)), optimum, color="black", linestyle="--", linewidth=1.0, marker="_", markersize=14)


def _legend(outcomes: list[TransferOutcome]) -> list[Line2D]:
    algos = sorted({o.algo for o in outcomes}, key=lambda a: (ALGO_ORDER.get(a, 9), a))
    modes = [m for m in MODES if any(o.mode == m for o in outcomes)]
    handles = [Line2D([], [], color=algo_colour(a), linewidth=6, alpha=0.7, label=algo_name(a)) for a in algos]
    for mode in modes:
        marker, style = MODE_STYLE[mode]
        handles.append(Line2D([], [], color="0.3", marker=marker, linestyle=style, label=MODE_NAMES[mode]))
    handles.append(Line2D([], [], color="black", linestyle="--", label="the field's expected optimum"))
    handles.append(Line2D([], [], color="0.3", marker="o", markerfacecolor="none", linestyle="none",
                          label="no seed reached it (mean budget)"))  # fmt: skip
    return handles


def make_transfer(groups: list[RunGroup], options: PlotOptions, warn: list[str]) -> list[Path]:
    """Write ``transfer``: one row per case, columns episodes / minutes to the optimum and test reward."""
    runs = target_runs(groups)
    if not runs:
        raise FigureSkipped("no fine-tune or zero-shot runs (transfer.mode) to compare")
    outcomes = transfer_table(groups, options, warn)
    cases, levels = sorted({o.case for o in outcomes}), _gap_levels(outcomes)
    fig, axes = plt.subplots(len(cases), 3, figsize=(16, 4.4 * len(cases)), squeeze=False)
    target = "optimum" if options.threshold == 1.0 else f"{options.threshold:g} x optimum"
    for row, case in zip(axes, cases, strict=True):
        in_case = [o for o in outcomes if o.case == case]
        _draw_cost(row[0], in_case, levels, "episodes")
        _draw_cost(row[1], in_case, levels, "minutes")
        _draw_test(row[2], in_case, levels)
        row[0].set_yscale("symlog", linthresh=1.0)
        row[0].set_ylim(bottom=-0.3)
        row[1].set_yscale("log")
        row[1].yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        for ax in row[:2]:
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(NullFormatter())
        backend = runs[0].backend
        what = "compute + execution" if options.time_axis == "total" else "compute"
        row[0].set_ylabel(f"training episodes on {backend}")
        row[1].set_ylabel(f"minutes ({what},\nthe sim training included)")
        row[2].set_ylabel(f"test reward on {backend}")
        titles = (
            f"case {case}: {backend} episodes to the {target}",
            f"case {case}: minutes to the {target}",
            f"case {case}: test reward of the final policy",
        )
        for ax, title in zip(row, titles, strict=True):
            ax.set_title(title, fontsize=11)
            ax.set_xticks(range(len(levels)), [f"gap {level}" for level in levels])
            ax.set_xlim(-0.4, len(levels) - 0.6)
    fig.legend(handles=_legend(outcomes), loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=4)
    fig.suptitle("Sim-to-real transfer against the reality gap (mean over seeds, whiskers: their range; k/n: seeds "
                 "that reached it)", y=1.0)  # fmt: skip
    fig.tight_layout(w_pad=2.0)
    paths = save_figure(fig, options.out_dir, "transfer", options.formats)
    return paths + write_transfer_summary(summary_rows(outcomes), paired_tests(outcomes), options.out_dir)


def transfer_table(groups: list[RunGroup], options: PlotOptions, warn: list[str]) -> list[TransferOutcome]:
    """Every target-side run, measured (see :func:`measure`)."""
    costs = SourceCosts([run for group in groups for run in group.runs], options, warn)
    return [measure(run, costs, options) for run in target_runs(groups)]


SUMMARY_COLUMNS = (
    "case", "algo", "mode", "gap", "runs", "reached", "episodes_to_optimum", "minutes_to_optimum",
    "test_reward_mean", "test_reward_std", "expected_optimum", "target",
)  # fmt: skip


def summary_rows(outcomes: list[TransferOutcome]) -> list[dict]:
    """One row per case x algo x mode x gap: what the figure draws, as numbers (``transfer_summary.csv``).

    ``episodes_to_optimum`` and ``minutes_to_optimum`` are means over the ``reached`` runs (NaN when none);
    ``test_reward_*`` over the runs' mean test rewards; ``expected_optimum`` and ``target`` (threshold x it) over
    the runs.
    """
    keyed: dict[tuple, list[TransferOutcome]] = defaultdict(list)
    for o in outcomes:
        keyed[(o.case, o.algo, o.mode, o.gap)].append(o)
    levels = _gap_levels(outcomes)
    order = sorted(keyed, key=lambda k: (k[0], ALGO_ORDER.get(k[1], 9), k[1], MODES.index(k[2]), levels.index(k[3])))
    rows = []
    for key in order:
        items = keyed[key]
        hits = [o for o in items if o.episodes is not None]
        tests = [o.test_reward for o in items if np.isfinite(o.test_reward)]
        rows.append(
            {
                **dict(zip(("case", "algo", "mode", "gap"), key, strict=True)),
                "runs": len(items),
                "reached": len(hits),
                "episodes_to_optimum": float(np.mean([o.episodes for o in hits])) if hits else float("nan"),
                "minutes_to_optimum": float(np.mean([o.minutes for o in hits])) if hits else float("nan"),
                "test_reward_mean": float(np.mean(tests)) if tests else float("nan"),
                "test_reward_std": float(np.std(tests, ddof=1)) if len(tests) > 1 else float("nan"),
                "expected_optimum": float(np.mean([o.expected_optimum for o in items])),
                "target": float(np.mean([o.target for o in items])),
            }
        )
    return rows


#: (label, first (mode, gap), second (mode, gap) or None = same gap): one-sided "first > second" paired tests
COMPARISONS = (
    ("zero-shot: no gap > mild", ("zero_shot", "none"), ("zero_shot", "mild")),
    ("zero-shot: mild > strong", ("zero_shot", "mild"), ("zero_shot", "strong")),
    ("zero-shot: no gap > strong", ("zero_shot", "none"), ("zero_shot", "strong")),
    ("real only > zero-shot", ("none", None), ("zero_shot", None)),
    ("real only > fine-tune", ("none", None), ("finetune", None)),
)
TEST_COLUMNS = ("case", "algo", "comparison", "gap", "pairs", "mean_difference", "p_value")


def paired_tests(outcomes: list[TransferOutcome]) -> list[dict]:
    """One-sided Wilcoxon signed-rank tests on the test rewards, paired by seed (the same source agent and, within
    a gap level, the same field): does the zero-shot reward fall as the gap grows, and does real-only training beat
    zero-shot and fine-tuning at each level? ``p_value`` NaN where all pairs are equal or fewer than 2."""
    from scipy.stats import wilcoxon

    reward = {(o.case, o.algo, o.mode, o.gap, o.seed): o.test_reward for o in outcomes}
    levels = _gap_levels(outcomes)
    rows = []
    for case, algo in sorted({(o.case, o.algo) for o in outcomes}, key=lambda k: (k[0], ALGO_ORDER.get(k[1], 9))):
        seeds = sorted({o.seed for o in outcomes if (o.case, o.algo) == (case, algo)})
        for label, (mode_a, gap_a), (mode_b, gap_b) in COMPARISONS:
            for gap in [gap_a] if gap_a else levels:
                pairs = [
                    (reward.get((case, algo, mode_a, gap, s)), reward.get((case, algo, mode_b, gap_b or gap, s)))
                    for s in seeds
                ]
                known = [(a, b) for a, b in pairs if a is not None and b is not None and np.isfinite(a + b)]
                difference = np.array([a - b for a, b in known])
                p_value = float("nan")
                if len(known) >= 2 and np.any(difference != 0):
                    p_value = float(wilcoxon(difference, alternative="greater").pvalue)
                rows.append(
                    {
                        "case": case, "algo": algo, "comparison": label, "gap": gap if not gap_a else "",
                        "pairs": len(known), "p_value": p_value,
                        "mean_difference": float(difference.mean()) if len(known) else float("nan"),
                    }
                )  # fmt: skip
    return [row for row in rows if row["pairs"]]


def write_transfer_summary(rows: list[dict], tests: list[dict], out_dir: Path) -> list[Path]:
    """``transfer_summary.csv``, ``transfer_tests.csv`` and ``transfer_summary.md`` (both tables) in ``out_dir``."""
    import pandas as pd

    from sim2real.analysis.summary import markdown_table

    table = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    test_table = pd.DataFrame(tests, columns=list(TEST_COLUMNS))
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, tests_path, md_path = (out_dir / f"transfer_{n}" for n in ("summary.csv", "tests.csv", "summary.md"))
    table.to_csv(csv_path, index=False)
    test_table.to_csv(tests_path, index=False)
    md_path.write_text(
        "# Transfer summary\n\n"
        + markdown_table(table)
        + "\n\n## Paired tests of the test rewards (one-sided Wilcoxon signed-rank, paired by seed)\n\n"
        + markdown_table(test_table)
        + "\n"
    )
    return [csv_path, tests_path, md_path]
