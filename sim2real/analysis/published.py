"""The tables of the results pages, rendered from the shipped CSVs (so a test can check the pages against them).

A results page holds generated regions::

    <!-- generated: transfer_truth -->
    | ... the table ... |
    <!-- end generated -->

:func:`render` makes the table of a region's name from the CSV folder it is published from, and
:func:`fill_page` rewrites every region of a page (``scripts/publish_results.py``); ``tests`` compare each region
with :func:`render` of the shipped CSVs. Everything here reads CSVs only: ``transfer_summary.csv``,
``transfer_detection.csv``, ``transfer_tests.csv`` (the transfer study) and ``summary.csv`` (the paper study).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from sim2real.analysis.transfer import GAP_ORDER, MODE_NAMES

REGION = re.compile(r"(<!-- generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.DOTALL)
ALGO_NAMES = {"pilco": "Deep PILCO", "dqn": "DQL", "random": "random"}


def _number(value: float, digits: int = 2) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _count(value: float) -> str:
    return "–" if isinstance(value, float) and math.isnan(value) else f"{value:.3g}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def _levels(table: pd.DataFrame) -> list[str]:
    present = set(table["gap"])
    return [g for g in GAP_ORDER if g in present] + sorted(present - set(GAP_ORDER))


def _gap_header(gap: str) -> str:
    return f"{gap.removeprefix('strong_')} only" if gap.startswith("strong_") else f"gap {gap}"


def _series_name(mode: str, budget: int, full: int) -> str:
    if mode == "zero_shot":
        return MODE_NAMES[mode].split(" (")[0]
    name = MODE_NAMES[mode].split(" (")[0]
    return f"{name}, {budget} ep" if mode == "none" and budget < full else f"{name} ({budget} ep)"


def _series_rows(summary: pd.DataFrame) -> list[tuple[str, str, str, int, str]]:
    """(case, algo, mode, budget, label) of each row of a transfer table, in the summary's order."""
    keys = summary[["case", "algo", "mode", "train_episodes"]].drop_duplicates()
    full = summary[summary["mode"] == "none"].groupby(["case", "algo"])["train_episodes"].max()
    return [
        (case, algo, mode, int(budget), _series_name(mode, int(budget), int(full.get((case, algo), budget))))
        for case, algo, mode, budget in keys.itertuples(index=False)
    ]


def _cells(summary: pd.DataFrame, cell: Callable[[pd.Series], str], optimum: str | None) -> str:
    levels = _levels(summary)
    rows = []
    for case, algo, mode, budget, label in _series_rows(summary):
        part = summary[(summary["case"] == case) & (summary["algo"] == algo) & (summary["mode"] == mode)
                       & (summary["train_episodes"] == budget)].set_index("gap")  # fmt: skip
        rows.append(
            [case, ALGO_NAMES.get(algo, algo), label, *(cell(part.loc[g]) if g in part.index else "" for g in levels)]
        )
    if optimum is not None:
        for case in dict.fromkeys(summary["case"]):
            means = summary[summary["case"] == case].groupby("gap")[optimum].mean()
            rows.append([case, "", f"**the fields' {optimum.replace('_', ' ')}**",
                         *(_number(means.get(g, math.nan)) for g in levels)])  # fmt: skip
    return _table(["case", "algorithm", "mode", *(_gap_header(g) for g in levels)], rows)


def transfer_reward(folder: Path, metric: str) -> str:
    """Mean ± std over the seeds of the test reward (``metric``: ``test_true_reward`` or ``test_reward``)."""
    summary = pd.read_csv(folder / "transfer_summary.csv")
    optimum = "true_optimum" if metric == "test_true_reward" else "expected_optimum"
    return _cells(summary, lambda r: f"{_number(r[f'{metric}_mean'])} ± {_number(r[f'{metric}_std'])}", optimum)


def _reach(row: pd.Series, which: str) -> str:
    count = "reached" if which == "first" else "sustained"
    episodes, minutes = ("episodes_to_optimum", "minutes_to_optimum") if which == "first" else (
        "episodes_to_sustained", "minutes_to_sustained")  # fmt: skip
    head = f"{int(row[count])}/{int(row['runs'])}"
    return head if not row[count] else f"{head}, {_count(row[episodes])} ep, {_count(row[minutes])} min"


def transfer_reaching(folder: Path, which: str) -> str:
    """Seeds that reached the field's optimum (``which``: first or sustained) / seeds, mean episodes and minutes."""
    return _cells(pd.read_csv(folder / "transfer_summary.csv"), lambda r: _reach(r, which), None)


def transfer_detection(folder: Path) -> str:
    """The detector's precision and recall per case x gap level."""
    table = pd.read_csv(folder / "transfer_detection.csv")
    levels = _levels(table)
    rows = []
    for case in dict.fromkeys(table["case"]):
        part = table[table["case"] == case].set_index("gap")
        for what in ("precision", "recall"):
            rows.append([case, what, *(_number(part.loc[g, what]) if g in part.index else "" for g in levels)])
    return _table(["case", "detector", *(_gap_header(g) for g in levels)], rows)


def _p(value: float) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "–"
    return f"{value:.2g}" if value >= 0.001 else f"{value:.1e}"


def transfer_tests(folder: Path, metric: str) -> str:
    """The paired tests of one metric: per algorithm x comparison (rows) and gap level (columns), the mean
    difference, the raw p and Holm's p over the metric's family (bold where Holm's p <= 0.05)."""
    tests = pd.read_csv(folder / "transfer_tests.csv")
    tests = tests[tests["metric"] == metric]
    levels = _levels(tests)
    rows = []
    for (algo, comparison), part in tests.groupby(["algo", "comparison"], sort=False):
        part = part.set_index("gap")

        def cell(gap: str, part: pd.DataFrame = part) -> str:
            if gap not in part.index:
                return ""
            r = part.loc[gap]
            text = f"{r['mean_difference']:+.2f}; p {_p(r['p_value'])}, Holm {_p(r['p_holm'])} ({int(r['pairs'])})"
            return f"**{text}**" if r["p_holm"] <= 0.05 else text

        rows.append([ALGO_NAMES.get(algo, algo), comparison, *(cell(g) for g in levels)])
    return _table(["algorithm", "comparison (first > second)", *(_gap_header(g) for g in levels)], rows)


def paper_table(folder: Path) -> str:
    """The paper study per case x algorithm x backend (``summary.csv``): both ways of reaching the optimum, the
    test reward by the detector and by ground truth, and the clocks."""
    summary = pd.read_csv(folder / "summary.csv").fillna({"variant": ""})
    rows = []
    for r in summary.itertuples(index=False):
        where = r.backend + (f" ({r.variant})" if r.variant else "")
        first = f"{r.reached_optimum}/{r.runs}" + (
            f", {_count(r.episodes_to_optimum)} ep, {_count(r.minutes_to_optimum)} min" if r.reached_optimum else ""
        )
        held = f"{r.sustained_optimum}/{r.runs}" + (
            f", {_count(r.episodes_to_sustained)} ep, {_count(r.minutes_to_sustained)} min"
            if r.sustained_optimum
            else ""
        )
        rows.append([
            r.case, ALGO_NAMES.get(r.algo, r.algo), where, f"{r.train_episodes:.0f}", first, held,
            f"{_number(r.test_reward_mean)} ± {_number(r.test_reward_std)}",
            f"{_number(r.test_true_reward_mean)} ± {_number(r.test_true_reward_std)}",
            _number(r.compute_s_per_episode, 3), _number(r.exec_s_per_episode, 1), _number(r.setup_s, 1),
        ])  # fmt: skip
    header = ["case", "algorithm", "backend", "episodes", "first at the optimum: seeds, episodes, minutes",
              "sustained (3 in a row)", "test reward, detector", "test reward, ground truth", "compute s / episode",
              "execution s / episode", "set-up s"]  # fmt: skip
    return _table(header, rows)


#: region name -> (CSV folder key, renderer)
RENDERERS: dict[str, tuple[str, Callable[[Path], str]]] = {
    "transfer_truth": ("transfer", lambda f: transfer_reward(f, "test_true_reward")),
    "transfer_detector": ("transfer", lambda f: transfer_reward(f, "test_reward")),
    "transfer_sustained": ("transfer", lambda f: transfer_reaching(f, "sustained")),
    "transfer_first": ("transfer", lambda f: transfer_reaching(f, "first")),
    "transfer_detection": ("transfer", transfer_detection),
    "transfer_tests_truth": ("transfer", lambda f: transfer_tests(f, "true_reward")),
    "transfer_tests_detector": ("transfer", lambda f: transfer_tests(f, "reward")),
    "paper": ("paper", paper_table),
}


def render(name: str, folders: dict[str, Path]) -> str:
    """The table of region ``name`` from the CSVs in ``folders[<its key>]``."""
    key, renderer = RENDERERS[name]
    return renderer(folders[key])


def regions(text: str) -> dict[str, str]:
    """Region name -> its current body (the table, without the markers)."""
    return {m["name"]: m["body"].rstrip("\n") for m in REGION.finditer(text)}


def fill_page(text: str, folders: dict[str, Path]) -> str:
    """``text`` with every generated region's body replaced by its :func:`render` (unknown names raise)."""
    for name in regions(text):
        if name not in RENDERERS:
            raise KeyError(f"unknown generated region {name!r}; known: {sorted(RENDERERS)}")
    return REGION.sub(lambda m: f"{m[1]}{render(m['name'], folders)}\n{m[4]}", text)
