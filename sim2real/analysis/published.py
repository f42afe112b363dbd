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
from typing import Any, TypeAlias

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
    real = summary[summary["mode"] == "none"]
    full = {(c, a): int(real.loc[(real["case"] == c) & (real["algo"] == a), "train_episodes"].max())
            for c, a in zip(real["case"], real["algo"], strict=True)}  # fmt: skip
    rows = []
    for row in _records(keys):
        case, algo, mode, budget = str(row["case"]), str(row["algo"]), str(row["mode"]), int(row["train_episodes"])
        rows.append((case, algo, mode, budget, _series_name(mode, budget, full.get((case, algo), budget))))
    return rows


Row: TypeAlias = dict[str, Any]  #: one CSV row as plain values


def _records(table: pd.DataFrame) -> list[Row]:
    return [{str(k): v for k, v in row.items()} for row in table.to_dict(orient="records")]


def _cells(summary: pd.DataFrame, cell: Callable[[Row], str], optimum: str | None) -> str:
    levels = _levels(summary)
    rows = []
    for case, algo, mode, budget, label in _series_rows(summary):
        part = summary[(summary["case"] == case) & (summary["algo"] == algo) & (summary["mode"] == mode)
                       & (summary["train_episodes"] == budget)]  # fmt: skip
        by_gap = {row["gap"]: row for row in _records(part)}
        rows.append(
            [case, ALGO_NAMES.get(algo, algo), label, *(cell(by_gap[g]) if g in by_gap else "" for g in levels)]
        )
    if optimum is not None:
        for case in dict.fromkeys(summary["case"]):
            part = summary[summary["case"] == case]
            means = {g: float(part.loc[part["gap"] == g, optimum].mean()) for g in levels}
            rows.append(
                [case, "", f"**the fields' {optimum.replace('_', ' ')}**", *(_number(means[g]) for g in levels)]
            )
    return _table(["case", "algorithm", "mode", *(_gap_header(g) for g in levels)], rows)


def transfer_reward(folder: Path, metric: str) -> str:
    """Mean ± std over the seeds of the test reward (``metric``: ``test_true_reward`` or ``test_reward``)."""
    summary = pd.read_csv(folder / "transfer_summary.csv")
    optimum = "true_optimum" if metric == "test_true_reward" else "expected_optimum"
    return _cells(summary, lambda r: f"{_number(r[f'{metric}_mean'])} ± {_number(r[f'{metric}_std'])}", optimum)


def _reach(row: Row, which: str) -> str:
    if which == "first":
        return _reached(row, "reached", "episodes_to_optimum", "minutes_to_optimum")
    return _reached(row, "sustained", "episodes_to_sustained", "minutes_to_sustained")


def transfer_reaching(folder: Path, which: str) -> str:
    """Seeds that reached the field's optimum (``which``: first or sustained) / seeds, mean episodes and minutes."""
    return _cells(pd.read_csv(folder / "transfer_summary.csv"), lambda r: _reach(r, which), None)


def transfer_detection(folder: Path) -> str:
    """The detector's precision and recall per case x gap level."""
    table = pd.read_csv(folder / "transfer_detection.csv")
    levels = _levels(table)
    rows = []
    for case in dict.fromkeys(table["case"]):
        by_gap = {row["gap"]: row for row in _records(table[table["case"] == case])}
        for what in ("precision", "recall"):
            rows.append([case, what, *(_number(by_gap[g][what]) if g in by_gap else "" for g in levels)])
    return _table(["case", "detector", *(_gap_header(g) for g in levels)], rows)


def transfer_fields(folder: Path) -> str:
    """What each gap level does to the fields (``transfer_outcomes.csv``, one field per seed): the range over the
    fields of the detector's expected optimum and of the ground-truth optimum."""
    outcomes = pd.read_csv(folder / "transfer_outcomes.csv")
    fields = outcomes.drop_duplicates(subset=["case", "gap", "seed"])
    rows = []
    for case in dict.fromkeys(fields["case"]):
        for gap in _levels(fields):
            part = fields[(fields["case"] == case) & (fields["gap"] == gap)]
            if part.empty:
                continue
            spans = [f"{_number(part[c].min())}-{_number(part[c].max())}" for c in ("expected_optimum", "true_optimum")]
            rows.append([case, _gap_header(gap), str(len(part)), *spans])
    return _table(["case", "gap", "fields", "the detector's expected optimum", "the ground-truth optimum"], rows)


def _p(value: float) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "–"
    return f"{value:.2g}" if value >= 0.001 else f"{value:.1e}"


def _test_cell(row: Row | None) -> str:
    if row is None:
        return ""
    if not row["pairs"]:
        return f"{row['mean_difference']:+.2f}; all {int(row['seeds'])} pairs equal"
    text = f"{row['mean_difference']:+.2f}; p {_p(row['p_value'])}, Holm {_p(row['p_holm'])} ({int(row['pairs'])})"
    return f"**{text}**" if row["p_holm"] <= 0.05 else text


def transfer_tests(folder: Path, metric: str) -> str:
    """The paired tests of one metric: per algorithm x comparison (rows) and gap level (columns), the mean
    difference, the raw p and Holm's p over the metric's family (bold where Holm's p <= 0.05)."""
    tests = pd.read_csv(folder / "transfer_tests.csv")
    tests = tests[tests["metric"] == metric]
    levels = _levels(tests)
    rows = []
    for algo, comparison in dict.fromkeys(zip(tests["algo"], tests["comparison"], strict=True)):
        part = tests[(tests["algo"] == algo) & (tests["comparison"] == comparison)]
        by_gap = {row["gap"]: row for row in _records(part)}
        rows.append([ALGO_NAMES.get(algo, algo), comparison, *(_test_cell(by_gap.get(g)) for g in levels)])
    return _table(["algorithm", "comparison (first > second)", *(_gap_header(g) for g in levels)], rows)


def _reached(row: Row, count: str, episodes: str, minutes: str) -> str:
    head = f"{int(row[count])}/{int(row['runs'])}"
    return f"{head}, {_count(row[episodes])} ep, {_count(row[minutes])} min" if row[count] else head


def _paper_row(row: Row) -> list[str]:
    where = str(row["backend"]) + (f" ({row['variant']})" if row["variant"] else "")
    return [
        str(row["case"]), ALGO_NAMES.get(str(row["algo"]), str(row["algo"])), where, f"{row['train_episodes']:.0f}",
        _reached(row, "reached_optimum", "episodes_to_optimum", "minutes_to_optimum"),
        _reached(row, "sustained_optimum", "episodes_to_sustained", "minutes_to_sustained"),
        f"{_number(row['test_reward_mean'])} ± {_number(row['test_reward_std'])}",
        f"{_number(row['test_true_reward_mean'])} ± {_number(row['test_true_reward_std'])}",
        _number(row["compute_s_per_episode"], 3), _number(row["exec_s_per_episode"], 1), _number(row["setup_s"], 1),
    ]  # fmt: skip


def paper_table(folder: Path) -> str:
    """The paper study per case x algorithm x backend (``summary.csv``): both ways of reaching the optimum, the
    test reward by the detector and by ground truth, and the clocks."""
    summary = pd.read_csv(folder / "summary.csv").fillna({"variant": ""})
    rows = [_paper_row(row) for row in _records(summary)]
    header = ["case", "algorithm", "backend", "episodes", "first at the optimum: seeds, episodes, minutes",
              "sustained (3 in a row)", "test reward, detector", "test reward, ground truth", "compute s / episode",
              "execution s / episode", "set-up s"]  # fmt: skip
    return _table(header, rows)


#: the paper's own figures beside each headline row (Huang et al.: real robot, Deep PILCO against DQL)
PAPER_HEADLINES = {
    "1v1": "11 vs ~90 episodes (real)",
    "1v2": "~15 vs not within 400",
    "minutes": "under 1 h (Deep PILCO)",
    "compute": "~60 s vs ~3 s",
    "test": "Deep PILCO above DQL",
}


def _headline_group(summary: pd.DataFrame, algo: str, case: str) -> dict[str, Row]:
    """backend -> the main-grid row of ``algo`` on ``case`` (DQL: its preset's learning rate)."""
    part = summary[(summary["algo"] == algo) & (summary["case"] == case)]
    part = part[part["variant"].isin(["", "lr=0.001"])]
    return {str(row["backend"]): row for row in _records(part)}


def _sim_twin(rows: dict[str, Row], cell: Callable[[Row], str]) -> str:
    cells = [cell(rows[b]) if b in rows else "not run" for b in ("sim", "twin")]
    return " / ".join(cells)


def _episodes(count: str, episodes: str) -> Callable[[Row], str]:
    def cell(row: Row) -> str:
        if not row[count]:
            return f"never (0 of {int(row['runs'])})"
        mean = _count(row[episodes])
        return mean if row[count] == row["runs"] else f"{mean} ({int(row[count])} of {int(row['runs'])})"

    return cell


def headline_table(folder: Path) -> str:
    """The README's headline: Deep PILCO against DQL on the paper study's main grid (``summary.csv``), sim / twin
    per cell, means over the seeds that reached the optimum (how many, where not all), beside the paper."""
    summary = pd.read_csv(folder / "summary.csv").fillna({"variant": ""})
    algos = [a for a in ("pilco", "dqn") if a in set(summary["algo"])]
    groups = {(a, c): _headline_group(summary, a, c) for a in algos for c in ("1v1", "1v2")}

    def budget(algo: str) -> str:
        episodes = {
            int(r["train_episodes"]) for rows in (groups[algo, "1v1"], groups[algo, "1v2"]) for r in rows.values()
        }
        return "/".join(str(e) for e in sorted(episodes))

    def row(label: str, case: str, cell: Callable[[Row], str], paper: str) -> list[str]:
        return [label, *(_sim_twin(groups[a, case], cell) for a in algos), paper]

    rows = [
        row("episodes to the optimum, 1v1 (sim / twin)", "1v1", _episodes("reached_optimum", "episodes_to_optimum"),
            PAPER_HEADLINES["1v1"]),
        row("the same, sustained (3 in a row)", "1v1", _episodes("sustained_optimum", "episodes_to_sustained"), ""),
        row("episodes to the optimum, 1v2 (sim / twin)", "1v2", _episodes("reached_optimum", "episodes_to_optimum"),
            PAPER_HEADLINES["1v2"]),
        row("the same, sustained (3 in a row)", "1v2", _episodes("sustained_optimum", "episodes_to_sustained"), ""),
        row("minutes to the optimum, 1v2 (compute + execution)", "1v2",
            lambda r: _count(r["minutes_to_optimum"]) if r["reached_optimum"] else "never", PAPER_HEADLINES["minutes"]),
        row("computation per training episode, 1v2 (s)", "1v2", lambda r: _number(r["compute_s_per_episode"], 2),
            PAPER_HEADLINES["compute"]),
        row("final test reward, 1v2: detector, ground truth", "1v2",
            lambda r: f"{_number(r['test_reward_mean'], 1)}, {_number(r['test_true_reward_mean'], 1)}",
            PAPER_HEADLINES["test"]),
    ]  # fmt: skip
    header = ["", *(f"{ALGO_NAMES[a]} ({budget(a)} episodes)" for a in algos), "the paper"]
    return _table(header, rows)


#: region name -> (CSV folder key, renderer)
RENDERERS: dict[str, tuple[str, Callable[[Path], str]]] = {
    "transfer_truth": ("transfer", lambda f: transfer_reward(f, "test_true_reward")),
    "transfer_detector": ("transfer", lambda f: transfer_reward(f, "test_reward")),
    "transfer_sustained": ("transfer", lambda f: transfer_reaching(f, "sustained")),
    "transfer_first": ("transfer", lambda f: transfer_reaching(f, "first")),
    "transfer_detection": ("transfer", transfer_detection),
    "transfer_fields": ("transfer", transfer_fields),
    "transfer_tests_truth": ("transfer", lambda f: transfer_tests(f, "true_reward")),
    "transfer_tests_detector": ("transfer", lambda f: transfer_tests(f, "reward")),
    "paper": ("paper", paper_table),
    "headline": ("paper", headline_table),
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
