"""The transfer figure and its summary from synthetic runs: modes, gap levels, costs with the simulator counted."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support.fake_runs import FakeRunSpec, write_fake_run

from sim2real.analysis.groups import group_runs
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.report import plot_directory
from sim2real.analysis.runs import discover_runs
from sim2real.analysis.transfer import summary_rows, transfer_table

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "transfer_study.py"


def minutes(run_dir: Path) -> np.ndarray:
    train = pd.read_csv(run_dir / "episodes.csv").query("phase == 'train'")
    return np.cumsum(train["compute_s"] + train["exec_s"]).to_numpy() / 60


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """DQL on 1v2: sim sources (2 seeds); on the twin at gaps none and strong: real only, fine-tune, zero-shot."""
    root = tmp_path_factory.mktemp("transfer")
    for seed in range(2):
        source = write_fake_run(root / "sim" / f"s{seed}", FakeRunSpec("dqn", "1v2", "sim", seed, 20, learn_at=8))
        for gap, optimum in (("none", 7.4), ("strong", 8.6)):  # targets 7 and 9: the policy's 8 misses 9
            common = dict(case="1v2", backend="twin", seed=seed, gap=gap, expected_optimum=optimum)
            write_fake_run(root / "real" / f"{gap}{seed}", FakeRunSpec("dqn", **common, train_episodes=30, learn_at=12))
            finetune = FakeRunSpec("dqn", **common, train_episodes=6, learn_at=-10, transfer_mode="finetune",
                                   transfer_source=str(source))  # fmt: skip
            write_fake_run(root / "finetune" / f"{gap}{seed}", finetune)
            zero_shot = FakeRunSpec("dqn", **common, train_episodes=0, test_episodes=4, transfer_mode="zero_shot",
                                    transfer_source=str(source))  # fmt: skip
            write_fake_run(root / "zeroshot" / f"{gap}{seed}", zero_shot)
    return root


def test_outcomes_count_the_simulator_time_and_the_expected_optimum(study: Path) -> None:
    groups = group_runs(discover_runs(study, []))
    outcomes = {(o.mode, o.gap, o.seed): o for o in transfer_table(groups, PlotOptions(out_dir=study / "p"), [])}
    assert len(outcomes) == 12  # 3 modes x 2 gaps x 2 seeds on the twin; the sim runs are sources only
    for seed in range(2):
        sim_minutes = minutes(study / "sim" / f"s{seed}")[-1]
        zero = outcomes[("zero_shot", "none", seed)]
        assert (zero.episodes, zero.minutes) == (0, pytest.approx(sim_minutes))  # the oracle path tests 8 >= 7
        assert outcomes[("zero_shot", "strong", seed)].episodes is None  # 8 < 9 (8.6 rounded)
        assert outcomes[("zero_shot", "strong", seed)].test_reward == 8.0
        fine = outcomes[("finetune", "none", seed)]
        twin = pd.read_csv(study / "finetune" / f"none{seed}" / "episodes.csv").query("phase == 'train'")
        first = int(np.flatnonzero(twin["reward"].to_numpy() >= 7)[0])
        assert fine.episodes == first + 1
        assert fine.minutes == pytest.approx(sim_minutes + minutes(study / "finetune" / f"none{seed}")[first])
        real = outcomes[("none", "none", seed)]
        assert real.budget_episodes == 30 and real.target == 7.0 and real.expected_optimum == 7.4
    rows = {(r["mode"], r["gap"]): r for r in summary_rows(list(outcomes.values()))}
    assert rows[("zero_shot", "none")]["reached"] == 2 and rows[("zero_shot", "strong")]["reached"] == 0
    assert rows[("zero_shot", "strong")]["expected_optimum"] == 8.6 and rows[("zero_shot", "strong")]["target"] == 9
    assert np.isnan(rows[("zero_shot", "strong")]["episodes_to_optimum"])


def test_the_figure_and_the_table_are_written(study: Path, tmp_path: Path) -> None:
    report = plot_directory(study, PlotOptions(out_dir=tmp_path), ("transfer",))
    written = sorted(p.name for p in report.written)
    assert written == ["transfer.png", "transfer_summary.csv", "transfer_summary.md", "transfer_tests.csv"]
    table = pd.read_csv(tmp_path / "transfer_summary.csv")
    assert list(table["gap"].unique()) == ["none", "strong"] and len(table) == 6
    assert (tmp_path / "transfer.png").stat().st_size > 20_000


def test_modes_and_gaps_are_variants_of_the_other_figures(study: Path) -> None:
    labels = {g.key.variant_label for g in group_runs(discover_runs(study, [])) if g.key.backend == "twin"}
    assert labels == {"", "gap=strong", "gap=strong, transfer=finetune", "gap=strong, transfer=zero_shot",
                      "transfer=finetune", "transfer=zero_shot"}  # fmt: skip


def test_the_study_script_prints_its_commands_and_summarises(study: Path, tmp_path: Path) -> None:
    dry = subprocess.run(
        [sys.executable, str(SCRIPT), "--dry-run", "--seeds", "2", "--out", str(tmp_path / "s")],
        capture_output=True, text=True, timeout=60, check=True,
    )  # fmt: skip
    commands = [line for line in dry.stdout.splitlines() if line.startswith("$ sim2real-train -m")]
    assert len(commands) == 8  # sim x 2 algos, then real only, fine-tune, zero-shot per algorithm
    assert all("hydra/launcher=joblib" in c and "'seed=range(2)'" in c for c in commands)
    assert sum("transfer.mode=zero_shot" in c and "gap=none,mild,strong" in c for c in commands) == 2
    assert "'backend.gap.seed=${seed}'" in commands[2]
    summary = subprocess.run(
        [sys.executable, str(SCRIPT), "--summarize", str(study)], capture_output=True, text=True, timeout=120
    )
    assert summary.returncode == 0, summary.stderr
    lines = [json.loads(line) for line in summary.stdout.splitlines() if line.startswith("{")]
    rows = [line for line in lines if "comparison" not in line]
    assert len(rows) == 6 and {line["mode"] for line in rows} == {"none", "finetune", "zero_shot"}
    assert any(line.get("comparison") == "real only > zero-shot" for line in lines)


def test_paired_tests_compare_the_same_seeds() -> None:
    from sim2real.analysis.transfer import TransferOutcome, paired_tests

    def outcome(mode: str, gap: str, seed: int, reward: float) -> TransferOutcome:
        return TransferOutcome("dqn", "1v2", gap, mode, seed, 8.0, None, None, 10, 60.0, reward, 7.9)

    rewards = {("zero_shot", "none"): [8, 8, 7], ("zero_shot", "strong"): [1, 2, 3], ("none", "strong"): [5, 6, 5],
               ("none", "none"): [8, 8, 7]}  # fmt: skip
    outcomes = [outcome(m, g, s, r) for (m, g), values in rewards.items() for s, r in enumerate(values)]
    rows = {(r["comparison"], r["gap"]): r for r in paired_tests(outcomes)}
    falls = rows[("zero-shot: no gap > strong", "")]
    assert falls["pairs"] == 3 and falls["mean_difference"] == pytest.approx(17 / 3)
    assert falls["p_value"] == pytest.approx(1 / 8)  # all 3 differences positive: the exact one-sided p is 2**-3
    assert np.isnan(rows[("real only > zero-shot", "none")]["p_value"])  # equal rewards: no test
    assert rows[("real only > zero-shot", "strong")]["mean_difference"] == pytest.approx(10 / 3)
    assert ("zero-shot: no gap > mild", "") not in rows  # no mild runs: no pairs
