"""sim2real-plot numbers: statistics over seeds and the summary table on hand-made CSVs with hand-computed values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support.run_dirs import write_run

from sim2real.analysis.groups import group_runs
from sim2real.analysis.measures import reaching
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.outcomes import read_run_table
from sim2real.analysis.runs import discover_runs
from sim2real.analysis.stats import (
    first_reaching,
    first_sustained,
    mean_band,
    rolling_mean,
    t_quantile_975,
    time_grid_matrix,
)
from sim2real.analysis.summary import summary_from_runs, summary_table, write_summary


def rows(rewards: list[float], compute: float, exec_s: float, tests: list[float] = (), seed: int = 0) -> list[str]:
    """episodes.csv lines: training episodes with constant compute/exec seconds, then test episodes."""
    lines = [f"{i},train,{r},8.0,10,0,{compute},{exec_s},0.0,0.0,pilco,1v1,sim,{seed}" for i, r in enumerate(rewards)]
    lines += [f"{i},test,{r},8.0,10,0,0.0,30.0,0.0,0.0,pilco,1v1,sim,{seed}" for i, r in enumerate(tests)]
    return lines


@pytest.fixture()
def hand_made(tmp_path: Path) -> Path:
    """Three pilco seeds. A: reaches 8 at its 3rd episode, 1 min per episode. B: at its 1st, 0.5 min per
    episode. C: never. Tests: A 6 and 8, B 8, C none. None holds 8 for three episodes in a row."""
    write_run(tmp_path / "a", rows([0, 4, 8, 8], 1.0, 59.0, [6, 8], seed=0), algo="pilco", seed=0)
    write_run(tmp_path / "b", rows([8, 0, 0], 2.0, 28.0, [8], seed=1), algo="pilco", seed=1)
    write_run(tmp_path / "c", rows([1, 2], 3.0, 0.0, seed=2), algo="pilco", seed=2)
    return tmp_path


def test_summary_numbers_match_hand_computation(hand_made: Path) -> None:
    table = summary_table(group_runs(discover_runs(hand_made, [])))
    assert len(table) == 1
    row = table.iloc[0]
    assert (row.algo, row.case, row.backend, row.variant, row.runs, row.seeds) == (
        "pilco",
        "1v1",
        "sim",
        "",
        3,
        "0 1 2",
    )
    assert row.train_episodes == pytest.approx(3.0)  # (4 + 3 + 2) / 3
    assert row.reached_optimum == 2
    assert row.episodes_to_optimum == pytest.approx(2.0)  # (3 + 1) / 2
    assert row.episodes_to_optimum_std == pytest.approx(math.sqrt(2.0))
    assert row.minutes_to_optimum == pytest.approx(1.75)  # (3 x 1 min + 1 x 0.5 min) / 2
    assert row.compute_s_per_episode == pytest.approx(16 / 9)  # (4 x 1 + 3 x 2 + 2 x 3) / 9
    assert row.exec_s_per_episode == pytest.approx(320 / 9)  # (4 x 59 + 3 x 28) / 9
    # over the seeds' mean test rewards: A 7, B 8 (C has none)
    assert (row.test_episodes, row.test_reward_mean, row.test_reward_std) == (3, 7.5, pytest.approx(math.sqrt(0.5)))
    assert row.sustained_optimum == 0 and np.isnan(row.episodes_to_sustained)  # 3 in a row: none of them
    assert np.isnan(row.test_true_reward_mean) and np.isnan(row.detector_precision)  # no ground truth logged
    assert (row.optimum, row.setup_runs) == (8.0, 0) and np.isnan(row.setup_s)


def test_summary_files_are_written_with_notes(hand_made: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    paths = write_summary(group_runs(discover_runs(hand_made, [])), PlotOptions(out), ["lr_sweep skipped: no sweep"])
    assert [p.name for p in paths] == ["runs.csv", "summary.csv", "detection.csv", "summary.md"]
    assert pd.read_csv(out / "summary.csv")["episodes_to_optimum"].tolist() == [2.0]
    runs = read_run_table(out / "runs.csv")
    assert runs["episodes_to_optimum"].tolist()[:2] == [3.0, 1.0] and np.isnan(runs["episodes_to_optimum"][2])
    recomputed = summary_from_runs(runs).astype({"variant": object})  # the published table, from runs.csv alone
    published = pd.read_csv(out / "summary.csv").fillna({"variant": ""})
    pd.testing.assert_frame_equal(recomputed, published, check_dtype=False)
    markdown = (out / "summary.md").read_text()
    assert "| pilco | 1v1 | sim | – | 3 | 8 | 2 | 2 |" in markdown
    assert "- lr_sweep skipped: no sweep" in markdown
    assert "- 3 run(s) have no setup.csv" in markdown


def test_reaching_counts_iterations_and_minutes_to_a_threshold(hand_made: Path) -> None:
    runs = {r.seed: r for r in discover_runs(hand_made, [])}
    a = reaching(runs[0], target=4.0)
    assert (a.episodes, a.iterations, a.minutes) == (2, 20, pytest.approx(2.0))
    held = reaching(runs[0], target=4.0, sustain=3)  # 4, 8, 8 from the second episode on
    assert (held.episodes, held.iterations, held.minutes) == (2, 20, pytest.approx(2.0))
    assert not reaching(runs[0], target=8.0, sustain=3).reached  # 8, 8 and the run ends
    compute_only = reaching(runs[1], target=8.0, time_axis="compute")
    assert compute_only.minutes == pytest.approx(2.0 / 60)
    never = reaching(runs[2], target=4.0)
    assert not never.reached and (never.budget_episodes, never.budget_iterations) == (2, 20)
    assert never.budget_minutes == pytest.approx(0.1)  # 2 x 3 s


def test_t_interval_matches_hand_computation() -> None:
    band = mean_band(np.array([[1.0, 0.0], [2.0, np.nan], [3.0, np.nan]]), "t")
    half = 4.303 * 1.0 / math.sqrt(3)  # t(0.975, 2) x sample std 1 / sqrt(3), t from a printed table
    assert band.mean == pytest.approx([2.0, 0.0])
    assert band.low[0] == pytest.approx(2.0 - half, abs=1e-3) and band.high[0] == pytest.approx(2.0 + half, abs=1e-3)
    assert band.low[1] == band.high[1] == 0.0 and list(band.count) == [3, 1]  # one seed: no band


def test_bootstrap_band_is_reproducible_and_inside_the_data() -> None:
    values = np.array([[0.0, 5.0], [4.0, 5.0], [8.0, 5.0], [2.0, 5.0]])
    first, second = mean_band(values, "bootstrap", seed=3), mean_band(values, "bootstrap", seed=3)
    assert np.array_equal(first.low, second.low)
    assert 0.0 <= first.low[0] < 3.5 < first.high[0] <= 8.0
    assert first.low[1] == first.high[1] == 5.0


def test_t_quantiles_match_a_printed_table() -> None:
    assert t_quantile_975(6) == pytest.approx(2.447, abs=1e-3)
    assert t_quantile_975(50) == pytest.approx(2.009, abs=1e-3)
    assert t_quantile_975(1000) == pytest.approx(1.962, abs=1e-3)
    with pytest.raises(ValueError, match="degrees of freedom"):
        t_quantile_975(0)


def test_rolling_mean_is_centred_over_the_window() -> None:
    assert rolling_mean(np.array([0.0, 6.0, 0.0, 6.0, 0.0]), 3) == pytest.approx([3.0, 2.0, 4.0, 2.0, 3.0])
    assert rolling_mean(np.array([1.0, 2.0]), 1) == pytest.approx([1.0, 2.0])


def test_time_grid_holds_previous_value_and_is_nan_outside_a_seed() -> None:
    grid, values = time_grid_matrix(
        [np.array([1.0, 2.0, 4.0]), np.array([2.0])], [np.array([1, 2, 3]), np.array([9])], 5
    )
    assert grid == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0])
    assert np.array_equal(values[0], [np.nan, 1, 2, 2, 3], equal_nan=True)
    assert np.array_equal(values[1], [np.nan, np.nan, 9, np.nan, np.nan], equal_nan=True)


def test_first_reaching() -> None:
    assert first_reaching(np.array([1.0, 7.999999999, 9.0]), 8.0) == 1
    assert first_reaching(np.array([1.0]), 8.0) is None


def test_first_sustained() -> None:
    assert first_sustained(np.array([8, 0, 8, 8, 7.9999999999, 1]), 8.0, 3) == 2
    assert first_sustained(np.array([8, 8, 0, 8, 8]), 8.0, 3) is None  # luck twice, never three in a row
    assert first_sustained(np.array([8, 8]), 8.0, 3) is None  # too short to show it
    assert first_sustained(np.array([9.0]), 8.0, 1) == first_reaching(np.array([9.0]), 8.0) == 0
