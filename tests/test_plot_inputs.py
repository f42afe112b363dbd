"""sim2real-plot input handling: finding runs, malformed files skipped with a warning naming them, grouping."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")

from support.run_dirs import HEADER, episode_line, write_run

from sim2real.analysis.groups import group_runs, primary_groups
from sim2real.analysis.runs import RunSkipped, discover_runs, load_run
from sim2real.experiment.runformat.columns import STEP_COLUMNS


def test_finds_runs_recursively_and_reads_identity(tmp_path: Path) -> None:
    write_run(tmp_path / "runs" / "a", seed=0)
    write_run(tmp_path / "multirun" / "2026" / "0", seed=1, algo="random")
    warn: list[str] = []
    runs = discover_runs(tmp_path, warn)
    assert warn == []
    assert sorted((r.algo, r.seed) for r in runs) == [("dqn", 0), ("random", 1)]
    assert list(runs[0].train["reward"]) in ([1.0, 2.0],)


def test_half_written_last_line_is_dropped_with_a_warning(tmp_path: Path) -> None:
    text = "\n".join([HEADER, episode_line(0, 1.0), episode_line(1, 2.0), "2,train,3.0,8.0,1"])
    run_dir = write_run(tmp_path / "r", text=text)
    warn: list[str] = []
    run = load_run(run_dir, warn)
    assert list(run.train["reward"]) == [1.0, 2.0]
    assert len(warn) == 1 and str(run_dir / "episodes.csv") in warn[0] and "half-written" in warn[0]


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        (HEADER + ",extra\n" + episode_line(0, 1.0) + ",5\n", "unknown ['extra']"),
        (HEADER.replace(",exec_s", "") + "\n", "missing ['exec_s']"),
        ("", "empty file"),
        (HEADER + "\n", "no complete episode rows"),
        (HEADER + "\n" + episode_line(0, 1.0) + ",1,2,3\n" + episode_line(1, 1.0) + "\n", "not a readable CSV"),
    ],
    ids=["unknown-column", "missing-column", "empty", "header-only", "ragged-row"],
)
def test_malformed_episodes_csv_skips_the_run_naming_the_file(tmp_path: Path, text: str, reason: str) -> None:
    run_dir = write_run(tmp_path / "bad", text=text)
    write_run(tmp_path / "good")
    warn: list[str] = []
    runs = discover_runs(tmp_path, warn)
    assert [r.path for r in runs] == [tmp_path / "good"]
    assert len(warn) == 1
    assert str(run_dir / "episodes.csv") in warn[0] and reason in warn[0]


def test_partial_dirs_are_skipped_naming_the_missing_file(tmp_path: Path) -> None:
    no_csv = tmp_path / "started"
    (no_csv / ".hydra").mkdir(parents=True)
    (no_csv / ".hydra" / "config.yaml").write_text("algo: {name: dqn}\n")
    no_config = tmp_path / "copied"
    no_config.mkdir()
    (no_config / "episodes.csv").write_text(HEADER + "\n" + episode_line(0, 1.0) + "\n")
    broken = write_run(tmp_path / "broken")
    (broken / ".hydra" / "config.yaml").write_text("algo: [unclosed\n")
    warn: list[str] = []
    assert discover_runs(tmp_path, warn) == []
    text = "\n".join(warn)
    assert str(no_csv / "episodes.csv") in text
    assert str(no_config / ".hydra" / "config.yaml") in text
    assert str(broken / ".hydra" / "config.yaml") in text and "YAML" in text


def test_non_numeric_rows_are_dropped(tmp_path: Path) -> None:
    run_dir = write_run(tmp_path / "r", lines=[episode_line(0, 1.0), episode_line(1, 2.0).replace(",2.0,", ",oops,")])
    warn: list[str] = []
    run = load_run(run_dir, warn)
    assert list(run.train["reward"]) == [1.0]
    assert "dropped 1 row" in warn[0]


def test_config_interpolations_are_resolved_and_an_unresolvable_one_skips_the_run_naming_it(tmp_path: Path) -> None:
    run_dir = write_run(tmp_path / "r", seed=3, config_extra={"backend": {"gap": {"seed": "${seed}"}}})
    warn: list[str] = []
    assert load_run(run_dir, warn).config["backend"]["gap"]["seed"] == 3 and not warn  # a multirun's override
    bad = write_run(tmp_path / "bad", config_extra={"backend": {"gap": {"seed": "${nowhere}"}}})
    with pytest.raises(RunSkipped, match=r"config\.yaml: an interpolation cannot be resolved"):
        load_run(bad, warn)


def test_bad_steps_csv_keeps_the_run_without_trajectories(tmp_path: Path) -> None:
    run_dir = write_run(tmp_path / "r")
    (run_dir / "steps.csv").write_text(",".join(STEP_COLUMNS[:-1]) + "\n")
    warn: list[str] = []
    run = load_run(run_dir, warn)
    assert run.steps is None
    assert str(run_dir / "steps.csv") in warn[0] and "trajectories" in warn[0]


def test_swept_lr_splits_groups_and_default_merges_with_explicit_value(tmp_path: Path) -> None:
    write_run(tmp_path / "default", seed=0, overrides=["algo=dqn", "seed=0", "train.episodes=5"])
    write_run(tmp_path / "explicit", seed=1, overrides=["algo=dqn", "algo.lr=0.001", "seed=1", "train.episodes=9"])
    write_run(
        tmp_path / "high", seed=0, overrides=["algo=dqn", "algo.lr=0.1", "seed=0"], config_extra={"algo": {"lr": 0.1}}
    )
    groups = group_runs(discover_runs(tmp_path, []))
    by_variant = {g.key.variant: g.seeds for g in groups}
    assert by_variant == {(("algo.lr", "0.001"),): [0, 1], (("algo.lr", "0.1"),): [0]}
    assert [g.key.variant_label for g in primary_groups(groups)] == ["lr=0.001"]


def test_warm_start_is_a_flag_and_preset_files_with_another_name_are_variants(tmp_path: Path) -> None:
    for seed in range(2):
        write_run(tmp_path / f"cold{seed}", algo="pilco", seed=seed, overrides=["algo=pilco", f"seed={seed}"])
        write_run(
            tmp_path / f"warm{seed}",
            algo="pilco",
            seed=seed,
            overrides=["algo=pilco", f"algo.init_from=/runs/sim{seed}", f"seed={seed}"],
            config_extra={"algo": {"init_from": f"/runs/sim{seed}"}},
        )
    write_run(tmp_path / "small", seed=0, overrides=["algo=dqn_real", "seed=0"])
    groups = group_runs(discover_runs(tmp_path, []))
    labels = sorted((g.key.algo, g.key.variant_label, len(g.runs)) for g in groups)
    assert labels == [("dqn", "algo=dqn_real", 1), ("pilco", "", 2), ("pilco", "warm-started", 2)]
    assert [g.key.variant_label for g in primary_groups(groups) if g.key.algo == "pilco"] == [""]


def test_duplicated_episode_indices_are_dropped_with_a_warning(tmp_path: Path) -> None:
    """Two processes on one run dir used to leave 208 training episodes of 200, plotted without a word."""
    lines = [episode_line(0, 1.0), episode_line(1, 2.0), episode_line(1, 5.0), episode_line(2, 3.0)]
    run_dir = write_run(tmp_path / "r", lines=lines)
    steps_header = ",".join(STEP_COLUMNS)
    step = "{e},train,0,0,1.5,0.5,1.5,0.5,0,0,0.0,1,reached,10.0"
    (run_dir / "steps.csv").write_text("\n".join([steps_header, *(step.format(e=e) for e in (0, 1, 1, 2))]) + "\n")
    warn: list[str] = []
    run = load_run(run_dir, warn)
    assert list(run.train["reward"]) == [1.0, 2.0, 3.0]  # the first of each kept
    assert len(run.steps) == 3
    episodes_note = next(w for w in warn if "episodes.csv" in w)
    assert "1 row(s) repeat an earlier (phase, episode), first at phase train, episode 1" in episodes_note
    assert "two processes" in episodes_note and any("steps.csv" in w for w in warn)


def test_rewards_outside_0_to_n_iterations_are_dropped_with_a_warning(tmp_path: Path) -> None:
    lines = [episode_line(0, 1.0), episode_line(1, 11.0), episode_line(2, -1.0), episode_line(3, 10.0)]
    run_dir = write_run(tmp_path / "r", lines=lines)
    warn: list[str] = []
    run = load_run(run_dir, warn)
    assert list(run.train["reward"]) == [1.0, 10.0]
    assert len(warn) == 1 and "dropped 2 row(s) whose reward lies outside 0..n_iterations" in warn[0]
    assert "train episode 1: reward 11 of 10" in warn[0]


def test_an_unreadable_subfolder_is_named_instead_of_skipped_in_silence(tmp_path: Path, monkeypatch) -> None:
    write_run(tmp_path / "good")
    locked = tmp_path / "locked"
    write_run(locked / "run")
    real_scandir = os.scandir

    def scandir(path="."):  # what a folder without read permission does (root would read it anyway)
        if Path(path) == locked:
            raise PermissionError(13, "Permission denied", str(path))
        return real_scandir(path)

    monkeypatch.setattr(os, "scandir", scandir)
    warn: list[str] = []
    runs = discover_runs(tmp_path, warn)
    assert [r.path for r in runs] == [tmp_path / "good"]
    assert warn == [f"{locked}: cannot be read (Permission denied); runs inside it are skipped"]


def test_variants_that_tie_for_a_figure_get_a_note(tmp_path: Path) -> None:
    from sim2real.analysis.groups import tied_variant_notes

    for lr in (0.01, 0.1):
        write_run(tmp_path / f"lr{lr}", overrides=["algo=dqn", f"algo.lr={lr}", "seed=0"],
                  config_extra={"algo": {"lr": lr}})  # fmt: skip
    groups = group_runs(discover_runs(tmp_path, []))
    assert [g.key.variant_label for g in primary_groups(groups)] == ["lr=0.01"]
    (note,) = tied_variant_notes(groups)
    assert "dqn 1v1 sim: variants lr=0.01 and lr=0.1 tie (1 run(s) each); the figures show lr=0.01" in note
