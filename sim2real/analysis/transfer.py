"""The transfer study's numbers: each way of training for the real robot, against the reality gap.

Runs on the *target* backend (the backend of the fine-tune and zero-shot runs, e.g. ``twin``), per mode:

- **real only**: trained on the target from scratch (``transfer.mode=none``), at every budget the study ran (the
  full one, and the fine-tune's, so that the two meet at an equal number of target episodes);
- **fine-tune**: the final agent of a simulator run, trained further on the target (``transfer.mode=finetune``);
- **zero-shot**: that agent only tested on the target (``transfer.mode=zero_shot``, ``sim2real-eval``).

Per run (:class:`TransferOutcome`, written to ``transfer_outcomes.csv``, one row per seed): the mean test reward
of its final greedy policy by the detector and by ground truth; when it reached its field's optimum (the
detector's reward rounded, :func:`.measures.target_reward`): first (the paper's measure) and sustained (the first
of ``sustain`` consecutive training episodes at it; zero-shot: the median of its test episodes reaches it, resp.
``sustain`` consecutive test episodes do, and then costs 0 target episodes); the minutes to get there, compute +
execution, *the simulator's training included* (fine-tune and zero-shot add the whole training time of their
source run); the detector's confusion. ``transfer_summary.csv`` aggregates them per case x algo x mode x budget x
gap, ``transfer_detection.csv`` gives the detector's precision and recall per case x gap level, and
``transfer_tests.csv`` holds the paired tests (:mod:`.transfer_tests`), recomputable from ``transfer_outcomes.csv``
alone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from sim2real.analysis.groups import ALGO_ORDER, RunGroup, config_value
from sim2real.analysis.measures import (
    confusion,
    cumulative_minutes,
    episode_seconds,
    or_nan,
    reaching,
    run_gap,
    run_optimum,
    run_true_optimum,
    setup_seconds,
    target_reward,
)
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.runs import Run, RunSkipped, load_run
from sim2real.analysis.stats import first_reaching, first_sustained
from sim2real.experiment.runformat.layout import TRANSFER_RECORD

MODES = ("none", "finetune", "zero_shot")
MODE_NAMES = {"none": "real only", "finetune": "fine-tune (sim, then target)", "zero_shot": "zero-shot (sim policy)"}
#: gap levels first (in this order), then the one-family presets, then anything else by name
GAP_ORDER = ("none", "mild", "strong", "strong_map", "strong_sensing", "strong_localisation", "strong_navigation")


@dataclass(frozen=True)
class TransferOutcome:
    """One target-side run, measured (see the module docstring; minutes include the source's training).

    Attributes:
        algo, case, gap, mode, seed: what it is; ``train_episodes``: its training episodes on the target.
        target: the reward to reach; ``expected_optimum``, ``true_optimum``: its field's optima.
        episodes, minutes: to reach the target first (NaN: never); ``sustained_episodes``, ``sustained_minutes``:
            to the first of ``sustain`` consecutive episodes at it (NaN: never).
        budget_minutes: what the run spent in all (the source's minutes included).
        test_episodes, test_reward, test_true_reward: its test episodes and their mean rewards.
        test_detector, test_truth, test_true_pos: the detector's confusion over the test episodes, iterations;
            ``detector``, ``truth``, ``true_pos``: over all its episodes.
        setup_s: set-up wall seconds of the run itself (``setup.csv``; NaN when not measured).
    """

    algo: str
    case: str
    gap: str
    mode: str
    train_episodes: int
    seed: int
    target: float
    expected_optimum: float
    true_optimum: float
    episodes: float
    minutes: float
    sustained_episodes: float
    sustained_minutes: float
    budget_minutes: float
    test_episodes: int
    test_reward: float
    test_true_reward: float
    test_detector: float
    test_truth: float
    test_true_pos: float
    detector: float
    truth: float
    true_pos: float
    setup_s: float


OUTCOME_COLUMNS = tuple(f.name for f in fields(TransferOutcome))


def run_mode(run: Run) -> str:
    """``transfer.mode`` of a run (``none`` for runs from before transfers existed)."""
    value = config_value(run.config, "transfer.mode")
    return str(value) if value in MODES else "none"


class SourceCosts:
    """Training minutes of source runs, found among the plotted runs or read from disk (cached)."""

    def __init__(self, runs: list[Run], options: PlotOptions, warn: list[str]) -> None:
        self._runs = {run.path.resolve(): run for run in runs}
        self._options, self._warn = options, warn
        self._minutes: dict[Path, float] = {}

    def minutes(self, run: Run) -> float:
        """Training minutes of the run ``run`` started from (0 with a warning when it cannot be read)."""
        record = _read_json(run.path / TRANSFER_RECORD)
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


def _read_json(path: Path) -> dict:
    import json

    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) else {}


def _zero_shot_reach(tests: np.ndarray, target: float, sustain: int) -> tuple[bool, bool]:
    """(first, sustained) for a policy that is only tested: the median test reaches the target; ``sustain``
    consecutive test episodes do."""
    first = bool(len(tests)) and float(np.median(tests)) >= target - 1e-9
    return first, first_sustained(tests, target, sustain) is not None


def measure(run: Run, costs: SourceCosts, options: PlotOptions) -> TransferOutcome:
    """The cost and result of one target-side run (see the module docstring)."""
    mode, target = run_mode(run), target_reward(run, options.threshold)
    source_minutes = costs.minutes(run) if mode != "none" else 0.0
    test = run.test
    tests = test["reward"].to_numpy(dtype=float)
    minutes = cumulative_minutes(run, options.time_axis) + source_minutes
    budget = float(minutes[-1]) if len(minutes) else source_minutes
    if mode == "zero_shot":
        first, held = _zero_shot_reach(tests, target, options.sustain)
        reach = (0.0 if first else math.nan, source_minutes if first else math.nan)
        sustained = (0.0 if held else math.nan, source_minutes if held else math.nan)
    else:
        hit = first_reaching(run.train["reward"].to_numpy(dtype=float), target)
        reach = (math.nan, math.nan) if hit is None else (float(hit + 1), float(minutes[hit]))
        kept = reaching(run, target, options.time_axis, sustain=options.sustain)
        sustained = (or_nan(kept.episodes), or_nan(kept.minutes) + source_minutes)
    on_test = confusion(test)
    known = on_test.episodes > 0
    test_detector, test_truth, test_true_pos = on_test.counts()
    detector, truth, true_pos = confusion(run.episodes).counts()
    return TransferOutcome(
        algo=run.algo, case=run.case, gap=run_gap(run), mode=mode, train_episodes=len(run.train), seed=run.seed,
        target=target, expected_optimum=run_optimum(run), true_optimum=run_true_optimum(run), episodes=reach[0],
        minutes=reach[1], sustained_episodes=sustained[0], sustained_minutes=sustained[1], budget_minutes=budget,
        test_episodes=len(tests), test_reward=float(np.mean(tests)) if len(tests) else math.nan,
        test_true_reward=float(test["true_reward"].mean()) if known else math.nan,
        test_detector=test_detector, test_truth=test_truth, test_true_pos=test_true_pos,
        detector=detector, truth=truth, true_pos=true_pos, setup_s=setup_seconds(run)[0],
    )  # fmt: skip


def target_runs(groups: list[RunGroup]) -> list[Run]:
    """Runs of the transfer's target backend(s): fine-tune and zero-shot runs and real-only runs beside them."""
    runs = [run for group in groups for run in group.runs]
    targets = {run.backend for run in runs if run_mode(run) != "none"}
    return [run for run in runs if run.backend in targets]


def transfer_table(groups: list[RunGroup], options: PlotOptions, warn: list[str]) -> pd.DataFrame:
    """Every target-side run, measured: one row per run, columns :data:`OUTCOME_COLUMNS`, in a stable order."""
    costs = SourceCosts([run for group in groups for run in group.runs], options, warn)
    rows = [asdict(measure(run, costs, options)) for run in target_runs(groups)]
    table = pd.DataFrame(rows, columns=list(OUTCOME_COLUMNS))
    return sort_outcomes(table)


def gap_levels(gaps) -> list[str]:
    """The gap levels present, in :data:`GAP_ORDER`, then others by name."""
    present = set(gaps)
    return [g for g in GAP_ORDER if g in present] + sorted(present - set(GAP_ORDER))


def sort_outcomes(table: pd.DataFrame) -> pd.DataFrame:
    """Rows by case, algorithm (Deep PILCO first), mode, budget (largest first), gap level, seed."""
    levels = gap_levels(table["gap"])
    key = table.assign(
        _algo=table["algo"].map(lambda a: (ALGO_ORDER.get(a, 9), a)),
        _mode=table["mode"].map(MODES.index),
        _budget=-table["train_episodes"],
        _gap=table["gap"].map(levels.index),
    )
    order = key.sort_values(["case", "_algo", "_mode", "_budget", "_gap", "seed"], kind="stable").index
    return table.loc[order].reset_index(drop=True)


SUMMARY_COLUMNS = (
    "case", "algo", "mode", "train_episodes", "gap", "runs", "reached", "episodes_to_optimum", "minutes_to_optimum",
    "sustained", "episodes_to_sustained", "minutes_to_sustained", "test_reward_mean", "test_reward_std",
    "test_true_reward_mean", "test_true_reward_std", "expected_optimum", "true_optimum", "target",
    "test_precision", "test_recall", "setup_s",
)  # fmt: skip
ROW_KEY = ["case", "algo", "mode", "train_episodes", "gap"]


def _ratio(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


def _std(values: pd.Series) -> float:
    known = values.dropna()
    return float(known.std(ddof=1)) if len(known) > 1 else float("nan")


def summary_rows(outcomes: pd.DataFrame) -> pd.DataFrame:
    """One row per case x algo x mode x budget x gap (``transfer_summary.csv``): means over the runs that reached
    the optimum (first, sustained), mean and std over the runs' test rewards, the fields' optima (means), the
    detector's precision and recall over the test episodes."""
    rows = []
    for key, part in sort_outcomes(outcomes).groupby(ROW_KEY, sort=False):
        rows.append(
            {
                **dict(zip(ROW_KEY, key, strict=True)), "runs": len(part),
                "reached": int(part["episodes"].notna().sum()), "episodes_to_optimum": float(part["episodes"].mean()),
                "minutes_to_optimum": float(part["minutes"].mean()),
                "sustained": int(part["sustained_episodes"].notna().sum()),
                "episodes_to_sustained": float(part["sustained_episodes"].mean()),
                "minutes_to_sustained": float(part["sustained_minutes"].mean()),
                "test_reward_mean": float(part["test_reward"].mean()), "test_reward_std": _std(part["test_reward"]),
                "test_true_reward_mean": float(part["test_true_reward"].mean()),
                "test_true_reward_std": _std(part["test_true_reward"]),
                "expected_optimum": float(part["expected_optimum"].mean()),
                "true_optimum": float(part["true_optimum"].mean()), "target": float(part["target"].mean()),
                "test_precision": _ratio(float(part["test_true_pos"].sum()), float(part["test_detector"].sum())),
                "test_recall": _ratio(float(part["test_true_pos"].sum()), float(part["test_truth"].sum())),
                "setup_s": float(part["setup_s"].mean()),
            }
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


DETECTION_COLUMNS = ("case", "gap", "runs", "detector_rewarded", "true_rewarded", "true_pos", "precision", "recall")


def detection_rows(outcomes: pd.DataFrame) -> pd.DataFrame:
    """The detector against ground truth per case x gap level, over every iteration of every target-side run
    (all modes, training and test): precision = true_pos / detector_rewarded, recall = true_pos / true_rewarded."""
    known = sort_outcomes(outcomes).dropna(subset="detector")
    rows = []
    for (case, gap), part in known.groupby(["case", "gap"], sort=False):
        detector, truth, both = (float(part[c].sum()) for c in ("detector", "truth", "true_pos"))
        rows.append(
            {
                "case": case, "gap": gap, "runs": len(part), "detector_rewarded": int(detector),
                "true_rewarded": int(truth), "true_pos": int(both), "precision": _ratio(both, detector),
                "recall": _ratio(both, truth),
            }
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(DETECTION_COLUMNS))
