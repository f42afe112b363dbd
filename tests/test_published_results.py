"""The published results recompute from the shipped per-seed CSVs: every generated table of the README and the
results pages, the summary tables and the paired tests' p-values (with Holm's correction) of the transfer study."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sim2real.analysis.outcomes import read_run_table
from sim2real.analysis.published import RENDERERS, regions, render
from sim2real.analysis.summary import summary_from_runs
from sim2real.analysis.transfer import summary_rows
from sim2real.analysis.transfer_tests import paired_tests_from_table

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
FOLDERS = {"paper": FIGURES, "transfer": FIGURES / "transfer"}
PAGES = [
    page
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    if regions(page.read_text(encoding="utf-8"))
]


def test_the_results_pages_hold_generated_tables():
    names = {name for page in PAGES for name in regions(page.read_text(encoding="utf-8"))}
    assert names == set(RENDERERS)  # every table the pages publish, each from the CSVs


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_table_of_a_page_matches_the_shipped_csvs(page: Path):
    for name, body in regions(page.read_text(encoding="utf-8")).items():
        assert body == render(name, FOLDERS), f"{page.name}: table {name!r} differs from the CSVs; run " \
            "scripts/publish_results.py --tables-only"  # fmt: skip


def _same(recomputed: pd.DataFrame, shipped: pd.DataFrame) -> None:
    assert list(recomputed.columns) == list(shipped.columns)
    for column in shipped.columns:
        left, right = recomputed[column], shipped[column]
        if pd.api.types.is_numeric_dtype(right) and pd.api.types.is_numeric_dtype(left):
            assert np.allclose(left.to_numpy(float), right.to_numpy(float), rtol=1e-9, atol=1e-9, equal_nan=True), (
                column
            )
        else:
            assert left.fillna("").astype(str).tolist() == right.fillna("").astype(str).tolist(), column


def test_the_transfer_tests_recompute_from_the_per_seed_outcomes():
    outcomes = pd.read_csv(FOLDERS["transfer"] / "transfer_outcomes.csv")
    shipped = pd.read_csv(FOLDERS["transfer"] / "transfer_tests.csv")
    recomputed = paired_tests_from_table(outcomes)
    _same(recomputed, shipped)
    for metric, family in shipped.groupby("metric"):  # Holm over each metric's family, as stated
        known = family.dropna(subset="p_value")
        assert (family["family_size"] == len(known)).all()
        order = np.argsort(known["p_value"].to_numpy(), kind="stable")
        scaled = np.minimum(1, (len(known) - np.arange(len(known))) * known["p_value"].to_numpy()[order])
        assert np.allclose(np.maximum.accumulate(scaled), known["p_holm"].to_numpy()[order]), metric


def test_the_transfer_summary_recomputes_from_the_per_seed_outcomes():
    outcomes = pd.read_csv(FOLDERS["transfer"] / "transfer_outcomes.csv")
    _same(summary_rows(outcomes), pd.read_csv(FOLDERS["transfer"] / "transfer_summary.csv"))


def test_the_paper_summary_recomputes_from_the_per_seed_runs():
    runs = read_run_table(FOLDERS["paper"] / "runs.csv")
    _same(summary_from_runs(runs), pd.read_csv(FOLDERS["paper"] / "summary.csv").fillna({"variant": ""}))
