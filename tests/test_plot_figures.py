"""sim2real-plot figures from small synthetic runs (real presets, runner's CSV format), skips, and CLI exit codes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")

from support.fake_runs import FakeRunSpec, write_fake_run

from sim2real.analysis import curves
from sim2real.analysis.groups import group_runs
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.report import plot_directory
from sim2real.analysis.runs import discover_runs
from sim2real.analysis.sim_vs_real import compared_groups
from sim2real.analysis.sweep import sweep_panels
from sim2real.analysis.trajectories import greedy_path
from sim2real.apps.plot import main

FIGURE_FILES = [
    "curves_1v1.png", "curves_1v2.png", "lr_sweep.png", "test_rewards.png", "sim_vs_real.png", "trajectories.png",
    "runs.csv", "summary.csv", "detection.csv", "summary.md",
]  # fmt: skip


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small study: dqn + pilco x 1v1, 1v2 x sim, twin x 2 seeds, an lr sweep on 1v2 sim, a warm start."""
    root = tmp_path_factory.mktemp("study")
    for case in ("1v1", "1v2"):
        for backend in ("sim", "twin"):
            for seed in range(2):
                dqn = FakeRunSpec("dqn", case, backend, seed, train_episodes=24 + 4 * seed, learn_at=12)
                write_fake_run(root / "multirun" / f"{case}_{backend}" / f"dqn{seed}", dqn)
                pilco = FakeRunSpec("pilco", case, backend, seed, train_episodes=8, learn_at=3, compute_s=60)
                write_fake_run(root / "multirun" / f"{case}_{backend}" / f"pilco{seed}", pilco)
    for seed in range(2):
        sweep = FakeRunSpec("dqn", "1v2", "sim", seed, train_episodes=20, lr=0.1, lr_override=True, learn_at=40)
        write_fake_run(root / "multirun" / "sweep" / f"lr0.1_{seed}", sweep)
        source = root / "multirun" / "1v2_sim" / f"pilco{seed}"
        warm = FakeRunSpec(
            "pilco", "1v2", "twin", seed, train_episodes=5, learn_at=1, compute_s=60, init_from=str(source)
        )
        write_fake_run(root / "runs" / f"warm{seed}", warm)
    return root


def test_every_figure_is_written_from_a_study(study: Path, tmp_path: Path) -> None:
    report = plot_directory(study, PlotOptions(out_dir=tmp_path))
    assert list(report.skipped) == ["transfer"] and report.warnings == []  # no transfer runs: tests/test_plot_transfer
    assert (report.runs, report.groups) == (20, 10)  # dqn: 4 + the lr=0.1 sweep, pilco: 4 + warm
    assert sorted(p.name for p in report.written) == sorted(FIGURE_FILES)
    for path in report.written:
        assert path.stat().st_size > (10_000 if path.suffix == ".png" else 100), path


def test_curves_draw_the_mean_over_seeds(study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figures = []
    monkeypatch.setattr(curves, "save_figure", lambda fig, out, stem, formats: figures.append((stem, fig)) or [])
    groups = group_runs(discover_runs(study, []))
    curves.make_curves(groups, PlotOptions(out_dir=tmp_path, window=4))
    stem, fig = figures[0]
    assert stem == "curves_1v1"
    sim_axis = fig.axes[0]
    pilco = next(line for line in sim_axis.get_lines() if line.get_label() == "Deep PILCO")
    runs = [r for r in discover_runs(study, []) if (r.algo, r.case, r.backend) == ("pilco", "1v1", "sim")]
    expected = np.mean([r.train["reward"].to_numpy() for r in runs], axis=0)
    assert np.allclose(pilco.get_ydata(), expected)
    dql = next(line for line in sim_axis.get_lines() if line.get_label().startswith("DQL"))
    assert len(dql.get_xdata()) == 28  # the longer seed: seeds of different lengths are kept
    oracle = [line for line in sim_axis.get_lines() if line.get_label().startswith("oracle optimum")]
    assert oracle and oracle[0].get_ydata()[0] == 8.0


def test_time_axis_compute_only_and_majority_of_seeds(
    study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    figures = []
    monkeypatch.setattr(curves, "save_figure", lambda fig, out, stem, formats: figures.append(fig) or [])
    runs = discover_runs(study, [])
    curves.make_curves(group_runs(runs), PlotOptions(out_dir=tmp_path, time_axis="compute", ci="bootstrap"))
    episodes_axis, minutes_axis = figures[0].axes[:2]  # row sim: episodes, then minutes; row twin below
    assert episodes_axis.get_xscale() == minutes_axis.get_xscale() == "log"
    in_panel = [r for r in runs if (r.case, r.backend) == ("1v1", "sim")]
    longest_compute_min = max(r.train["compute_s"].sum() for r in in_panel) / 60
    drawn = np.concatenate([line.get_xdata() for line in minutes_axis.get_lines() if len(line.get_xdata()) > 2])
    assert drawn.max() == pytest.approx(longest_compute_min)  # the time grid ends with the longest seed
    assert drawn.min() > 0  # a geometric grid, starting at the first episode's end
    assert "compute only" in minutes_axis.get_xlabel()
    assert episodes_axis.get_xlim()[0] < 1 < 28 < episodes_axis.get_xlim()[1]  # both algorithms' whole runs
    band = curves.majority_only(curves.Band(*(np.ones(3) for _ in range(3)), np.array([3, 2, 1])), n_runs=3)
    assert np.array_equal(band.mean, [1.0, 1.0, np.nan], equal_nan=True)


def test_sweep_warm_start_and_trajectory_selection(study: Path) -> None:
    runs = discover_runs(study, [])
    groups = group_runs(runs)
    panels = sweep_panels(groups)
    assert list(panels) == [("dqn", "1v2", "sim", "algo.lr")]
    assert [value for value, _ in panels[("dqn", "1v2", "sim", "algo.lr")]] == [0.001, 0.1]
    bars = [(g.key.algo, g.key.case, g.key.backend, g.key.variant_label) for g in compared_groups(groups)]
    assert ("pilco", "1v2", "twin", "warm-started") in bars
    assert ("dqn", "1v2", "sim", "lr=0.1") not in bars
    run = next(r for r in runs if r.algo == "pilco")
    points, reward = greedy_path(run)
    assert points.shape == (11, 2) and np.allclose(points[0], [0.5, 0.5])
    assert reward == 8.0  # the synthetic policy follows the oracle's optimal actions


def test_absent_data_skips_figures_with_a_note(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    for seed in range(2):
        run_dir = write_fake_run(
            runs / f"s{seed}", FakeRunSpec("random", "1v1", "sim", seed, train_episodes=6, test_episodes=0)
        )
        (run_dir / "steps.csv").unlink()
    report = plot_directory(runs, PlotOptions(out_dir=tmp_path / "plots"))
    assert set(report.skipped) == {"lr_sweep", "test_rewards", "trajectories", "transfer"}
    written = sorted(p.name for p in report.written)
    assert written == ["curves_1v1.png", "detection.csv", "runs.csv", "sim_vs_real.png", "summary.csv", "summary.md"]
    assert "test_rewards skipped: no test episodes" in (tmp_path / "plots" / "summary.md").read_text()


def test_cli_exit_codes_and_formats(study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty"
    (empty / "half" / ".hydra").mkdir(parents=True)
    assert main([str(empty)]) == 1
    err = capsys.readouterr().err
    assert "no usable run" in err and str(empty / "half") in err
    for bad in (["--formats", "png,gif"], ["--threshold", "1.5"], ["--figures", "curves,nope"], ["--ci", "z"]):
        with pytest.raises(SystemExit) as stop:
            main([str(study), *bad])
        assert stop.value.code == 2, bad
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path / "missing")])
    assert stop.value.code == 2
    (tmp_path / "a_file").write_text("")
    for out, why in ((tmp_path / "a_file", "is a file, not a folder"), (Path("/proc/sim2real-plots"), "cannot be")):
        with pytest.raises(SystemExit) as stop:
            main([str(study), "--out", str(out)])
        assert stop.value.code == 2 and why in capsys.readouterr().err  # before any figure is drawn
    assert main([str(empty), "--out", str(tmp_path / "unused")]) == 1
    assert not (tmp_path / "unused").exists()  # made only to check it, removed when nothing went into it
    out = tmp_path / "plots"
    code = main(
        [str(study), "--out", str(out), "--figures", "test_rewards", "--formats", "png,pdf,svg", "--ci", "bootstrap"]
    )
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["test_rewards.pdf", "test_rewards.png", "test_rewards.svg"]


def test_greedy_path_falls_back_to_the_estimate_on_a_real_robot(tmp_path: Path) -> None:
    run_dir = write_fake_run(tmp_path / "ros", FakeRunSpec("dqn", "1v1", "sim", 0, train_episodes=2, test_episodes=1))
    steps = (run_dir / "steps.csv").read_text().splitlines()
    header = steps[0].split(",")
    blank = [header.index("true_x"), header.index("true_y")]
    rows = [",".join("" if i in blank else v for i, v in enumerate(line.split(","))) for line in steps[1:]]
    (run_dir / "steps.csv").write_text("\n".join([steps[0], *rows]) + "\n")
    run = discover_runs(tmp_path, [])[0]
    points, _ = greedy_path(run)
    test = run.steps[run.steps["phase"] == "test"].sort_values("t")
    assert np.allclose(points[1:], test[["est_x", "est_y"]].to_numpy())
    assert np.allclose(points[0], [0.5, 0.5])


def test_a_gap_run_is_drawn_on_its_drawn_field() -> None:
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    from sim2real.analysis.trajectories import draw_arena
    from sim2real.experiment.config.presets import preset
    from sim2real.experiment.factory import build_arena_env

    env = build_arena_env(
        case="1v2", backend={**preset("backend", "twin"), "gap": {**preset("gap", "strong"), "seed": 1}}
    )
    record = {"gap_active": True, "field": env.backend.field.record()}
    fig, ax = plt.subplots()
    draw_arena(ax, env.world, record)
    hatched = [p for p in ax.patches if p.get_hatch() == "///"]
    missing = [p for p in ax.patches if not p.get_fill() and mcolors.same_color(p.get_edgecolor(), "#d62728")]
    enemies = [p for p in ax.patches if p.get_fill() and mcolors.same_color(p.get_facecolor(), "black")]
    assert len(hatched) == len(record["field"]["extra_boxes"]) == 2  # the boxes the map does not know
    assert len(missing) == len(record["field"]["missing_obstacles"]) == 1  # the map obstacle that is not there
    true_enemies = [np.asarray(c) for c in record["field"]["enemies"]]
    assert [np.allclose(p.get_xy()[:4], c) for p, c in zip(enemies, true_enemies, strict=True)] == [True, True]
    plt.close(fig)
