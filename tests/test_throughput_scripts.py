"""The throughput benchmarks and the study runner: bad input is refused with the reason, the figures are there.

Speed itself is measured by the scripts (docs/results/throughput.md), never asserted here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli import subprocess_env
from support.scripts import load_script

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _script(name: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPTS / f"{name}.py"), *args],
        capture_output=True, text=True, timeout=timeout, env=subprocess_env(),
    )  # fmt: skip


def test_bench_sim_steps_0_exits_2_naming_the_option():
    result = _script("bench_sim", "--steps", "0")
    assert result.returncode == 2
    assert "--steps must be at least 1, got 0" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--steps", "-5"], "--steps must be at least 1"),
        (["--warmup", "-1"], "--warmup must be at least 0"),
        (["--backend", "ros"], "--backend ros is not a simulated backend"),
        (["--backend", "twin", "--gap", "nosuch"], "no gap preset 'nosuch'"),
        (["--case", "9v9"], "no case preset '9v9'"),
    ],
)
def test_bench_sim_refuses_bad_input_naming_it(args, named, capsys):
    bench = load_script("bench_sim")
    try:
        code = bench.main(args)
    except SystemExit as stop:
        code = stop.code
    assert code == 2
    assert named in capsys.readouterr().err


def test_bench_sim_reports_cpu_steps_per_s_beside_wall_on_a_gapped_twin():
    result = _script("bench_sim", "--steps", "30", "--warmup", "0", "--backend", "twin", "--gap", "strong")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["gap"] == "strong" and summary["backend"] == "twin" and summary["steps"] == 30
    assert summary["cpu_steps_per_s"] > 0 and summary["steps_per_s"] > 0
    assert summary["cpu_s"] > 0 and summary["wall_s"] >= summary["cpu_s"] * 0.5


@pytest.mark.parametrize(
    "args", [["--episodes", "0"], ["--threads", "0"], ["--compare-updates", "-1"], ["--case", "9v9"]]
)
def test_bench_dqn_refuses_bad_input_naming_it(args):
    result = _script("bench_dqn", *args)
    assert result.returncode == 2
    assert args[0] in result.stderr or "no case preset" in result.stderr
    assert "Traceback" not in result.stderr


def test_bench_dqn_reports_wall_cpu_and_the_framework_overhead(capsys):
    bench = load_script("bench_dqn")
    assert bench.main(["--episodes", "2", "--compare-updates", "4"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("median_s", "median_cpu_s", "tianshou_update_cpu_ms", "bare_torch_update_cpu_ms"):
        assert summary[key] > 0, key
    assert summary["updates_per_episode"] == 10 and summary["updates_compared"] == 4
    expected = round(summary["tianshou_update_cpu_ms"] - summary["bare_torch_update_cpu_ms"], 3)
    assert summary["tianshou_overhead_cpu_ms"] == pytest.approx(expected, abs=2e-3)


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--seeds", "0"], "--seeds must be at least 1"),
        (["--jobs", "0"], "--jobs must be at least 1"),
        (["--episodes", "0"], "--episodes must be at least 1"),
        (["--warm-episodes", "0"], "--warm-episodes must be at least 1"),
        (["--eval-episodes", "-1"], "--eval-episodes must be at least 0"),
        (["--sweep-backend", "ros"], "--sweep-backend must be a simulated backend"),
        (["--out", "/dev/null/study"], "cannot be created"),
    ],
)
def test_reproduce_paper_refuses_bad_input_even_in_a_dry_run(args, named, capsys):
    reproduce = load_script("reproduce_paper")
    with pytest.raises(SystemExit) as stop:
        reproduce.parse_args([*args, "--dry-run"])
    assert stop.value.code == 2
    assert named in capsys.readouterr().err


def test_reproduce_paper_refuses_a_study_folder_that_holds_something(tmp_path, capsys):
    (tmp_path / "old").write_text("x")
    reproduce = load_script("reproduce_paper")
    with pytest.raises(SystemExit):
        reproduce.parse_args(["--out", str(tmp_path)])
    assert "already exists and is not an empty folder" in capsys.readouterr().err


@pytest.mark.e2e
def test_a_study_reuses_its_workers_across_stages_and_times_each(tmp_path, monkeypatch, capsys):
    """Two one-job stages through the joblib launcher in this process: one worker ran both, each job left its
    clock, and the stage timing adds up (the jobs' episodes inside the stage's CPU)."""
    from sim2real.apps.study import JOB_CLOCK, Study

    monkeypatch.chdir(tmp_path)
    study = Study(out=tmp_path / "study", jobs=1)
    common = ["algo=random", "seed=0", "train.episodes=2", "eval.episodes=1", "output.progress=false"]
    try:
        assert study.stage("first", [*common, "case=1v1"]) == 0
        assert study.stage("second", [*common, "case=1v2"]) == 0
    finally:
        study.close()
    first, second = study.timings
    assert first.jobs == second.jobs == 1
    assert first.worker_pids == second.worker_pids  # the same warm worker
    for timing in study.timings:
        assert 0 < timing.episodes_cpu_s <= timing.cpu_s
        assert 0 <= timing.outside_cpu_share < 1
    clocks = list((tmp_path / "study").rglob(JOB_CLOCK))
    assert len(clocks) == 2 and all(json.loads(p.read_text())["cpu_s"] > 0 for p in clocks)
    rows = [json.loads(line) for line in study.write_timing().read_text().splitlines()]
    assert [row["stage"] for row in rows] == ["first", "second", "total"]
    assert "[second]" in capsys.readouterr().out


def test_bench_study_passes_its_arguments_and_reports_each_study(tmp_path):
    refused = _script("bench_study", "--study", "paper", "--root", str(tmp_path), "--", "--seeds", "0")
    assert refused.returncode == 1
    assert "--seeds must be at least 1" in refused.stderr
    assert json.loads(refused.stdout.strip().splitlines()[-1])["exit_code"] == 2
    planned = _script("bench_study", "--study", "paper", "--root", str(tmp_path), "--", "--dry-run", "--seeds", "1")
    assert planned.returncode == 0, planned.stderr
    summary = json.loads(planned.stdout.strip().splitlines()[-1])
    assert summary["study"] == "paper" and summary["target_wall_min"] == 12.0 and summary["stages"] == []
    assert planned.stdout.count("$ sim2real-train -m") == 4
