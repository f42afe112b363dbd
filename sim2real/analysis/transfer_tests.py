"""``transfer_tests.csv``: the transfer study's paired tests, computed from ``transfer_outcomes.csv`` alone.

See :func:`paired_tests_from_table` for the pairs, the rounding, the zero method, the exact p and the family of
Holm's correction.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from sim2real.analysis.groups import ALGO_ORDER
from sim2real.analysis.stats import holm, paired_signed_rank
from sim2real.analysis.transfer import gap_levels

METRICS = {"true_reward": "test_true_reward", "reward": "test_reward"}  #: tested metric -> outcome field


@dataclass(frozen=True)
class Comparison:
    """A one-sided paired comparison ``first > second`` at a gap level: (mode, budget) selectors and the gap of
    each side (None: the level tested). A budget of None is the mode's largest (``"finetune"``: the fine-tune's)."""

    label: str
    first: tuple[str, str | None]
    second: tuple[str, str | None]
    first_gap: str | None = None
    second_gap: str | None = None


COMPARISONS = (
    Comparison("zero-shot: no gap > gap", ("zero_shot", None), ("zero_shot", None), first_gap="none"),
    Comparison("real only > zero-shot", ("none", None), ("zero_shot", None)),
    Comparison("real only > fine-tune", ("none", None), ("finetune", None)),
    Comparison("fine-tune > real only, same target episodes", ("finetune", None), ("none", "finetune")),
)
TEST_COLUMNS = (
    "metric", "algo", "comparison", "gap", "seeds", "zero_differences", "pairs", "mean_difference", "statistic",
    "p_value", "p_holm", "family_size",
)  # fmt: skip


def _side(part: pd.DataFrame, mode: str, budget: str | None, gap: str) -> pd.DataFrame:
    """The runs of one side: ``mode`` at ``gap``; its largest budget, or (``budget="finetune"``) the fine-tune's."""
    rows = part[(part["mode"] == mode) & (part["gap"] == gap)]
    if rows.empty:
        return rows
    if budget == "finetune":
        tuned = part.loc[part["mode"] == "finetune", "train_episodes"]
        wanted = int(tuned.max()) if len(tuned) else -1
        real_budgets = part.loc[part["mode"] == "none", "train_episodes"]
        if wanted < 0 or wanted == int(real_budgets.max()):  # no shorter real-only runs: nothing to pair
            return rows.iloc[0:0]
        return rows[rows["train_episodes"] == wanted]
    return rows[rows["train_episodes"] == rows["train_episodes"].max()]


def _resolution(outcomes: pd.DataFrame) -> float:
    """The resolution of a mean test reward: 1 / the least common multiple of the runs' test episode counts."""
    counts = [int(n) for n in outcomes["test_episodes"].unique() if n > 0]
    return 1.0 / math.lcm(*counts) if counts else 1.0


def paired_tests_from_table(outcomes: pd.DataFrame) -> pd.DataFrame:
    """The one-sided paired tests of the test rewards (``transfer_tests.csv``), from ``transfer_outcomes.csv``.

    Pairs are (case, seed): the same field (within a gap level) and the same source agent, both cases pooled
    (14 pairs from 7 seeds; the smallest exact p of 7 pairs, 1/128, could not survive a correction for the
    family). Each :data:`COMPARISONS` entry at each gap level (the gap comparisons at every level but none), per
    algorithm and per metric (:data:`METRICS`: ground truth and the detector's count). Differences are rounded to
    the reward's resolution (:func:`_resolution`), zero differences dropped (``pairs`` counts the rest), the exact
    p computed by :func:`.stats.paired_signed_rank`. Family: every test of one metric in the table; ``p_holm`` is
    Holm's adjustment over that family (``family_size`` tests with a p-value).
    """
    levels = gap_levels(outcomes["gap"])
    resolution = _resolution(outcomes)
    rows = []
    for metric, column in METRICS.items():
        for algo in sorted(outcomes["algo"].unique(), key=lambda a: (ALGO_ORDER.get(a, 9), a)):
            part = outcomes[outcomes["algo"] == algo]
            for comparison in COMPARISONS:
                for gap in levels:
                    if comparison.first_gap == gap:
                        continue
                    first = _side(part, *comparison.first, comparison.first_gap or gap)
                    second = _side(part, *comparison.second, comparison.second_gap or gap)
                    paired = first.merge(second, on=["case", "seed"], suffixes=("_a", "_b"))
                    paired = paired.dropna(subset=[f"{column}_a", f"{column}_b"])
                    if paired.empty:
                        continue
                    test = paired_signed_rank(
                        paired[f"{column}_a"].to_numpy(dtype=float),
                        paired[f"{column}_b"].to_numpy(dtype=float),
                        resolution,
                    )
                    rows.append({"metric": metric, "algo": algo, "comparison": comparison.label, "gap": gap,
                                 **asdict(test)})  # fmt: skip
    table = pd.DataFrame(rows, columns=[c for c in TEST_COLUMNS if c not in ("p_holm", "family_size")])
    table["p_holm"], table["family_size"] = np.nan, 0
    for metric in METRICS:
        family = table["metric"] == metric
        table.loc[family, "p_holm"] = holm(table.loc[family, "p_value"].to_numpy(dtype=float))
        table.loc[family, "family_size"] = int(table.loc[family, "p_value"].notna().sum())
    return table[list(TEST_COLUMNS)]
