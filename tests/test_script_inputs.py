"""The scripts refuse bad input with one line and a non-zero exit, and --dry-run checks every input and runs
nothing (the scripts are called in this process; none of these cases computes anything)."""

from __future__ import annotations

import json

import pytest
from support.scripts import load_script


def exit_code(main, argv: list[str]) -> int:
    try:
        code = main(argv)
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else 1
    return code or 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--gaps", "bogus"], "there is no gap preset 'bogus'"),
        (["--set", "range_noise=nan"], "backend.gap.range_noise = nan must be a finite number"),
        (["--set", "nokey=1"], "full key: backend.gap.nokey"),
        (["--set", "oops"], "--set 'oops': expected KEY=VALUE"),
        (["--fields", "0"], "--fields 0: at least 1"),
        (["--cases", "1v9"], "there is no case preset '1v9'"),
    ],
)
def test_gap_survey_refuses_bad_input(argv: list[str], message: str, capsys) -> None:
    assert exit_code(load_script("gap_survey").main, [*argv, "--dry-run"]) == 2
    assert message in capsys.readouterr().err


def test_gap_survey_dry_run_lists_what_would_run(capsys) -> None:
    assert (
        exit_code(load_script("gap_survey").main, ["--gaps", "strong", "--set", "clutter_rate=0.5", "--dry-run"]) == 0
    )
    planned = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(p["case"], p["gap"], p["clutter_rate"]) for p in planned] == [(c, "strong", 0.5) for c in ("1v1", "1v2")]


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["--port", "99999", "--measure", "refused"], 2, "--port 99999: a TCP port is 1..65535"),
        (["--measure", "refused", "--moves", "0"], 2, "--moves 0: at least 1 move"),
        (["--measure", "refused", "--warm-s", "nan"], 2, "--warm-s nan"),
        (["--port", "1", "--measure", "refused"], 3, "no rosbridge at ws://127.0.0.1:1"),
    ],
)
def test_bench_ros_faults_refuses_bad_input_and_a_missing_bridge(argv, code: int, message: str, capsys) -> None:
    assert exit_code(load_script("bench_ros_faults").main, argv) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--compare", "nope1", "nope2"], "--compare: nope1 does not exist"),
        (["--compare", "one"], "--compare needs two or more sweep dirs"),
        (["--seeds", "0"], "--seeds 0: at least 1"),
        (["--timeout", "-1"], "--timeout -1.0: seconds, positive"),
        (["--algo", "nope"], "--algo nope: not one of the algo presets"),
    ],
)
def test_bench_launchers_refuses_bad_input(argv: list[str], message: str, capsys, tmp_path) -> None:
    assert exit_code(load_script("bench_launchers").main, [*argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_bench_launchers_compare_refuses_folders_without_jobs(tmp_path, capsys) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert exit_code(load_script("bench_launchers").main, ["--compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 2
    assert "holds no sweep jobs" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "argv", "message"),
    [
        ("bench_pilco_steps", ["--steps", "0"], "--steps must be at least 1, got 0"),
        ("bench_pilco_steps", ["--batch", "-5"], "--batch must be at least 1, got -5"),
        ("bench_pilco_steps", ["--dropout", "nan"], "--dropout must be in [0, 1), got nan"),
        ("bench_pilco_steps", ["--max-segment", "0"], "--max-segment: must be at least 1, got 0"),
        ("bench_pilco_steps", ["--policy-bases", "0"], "--policy-bases: must be at least 1, got 0"),
        ("bench_pilco_steps", ["--discrete", "1"], "--discrete is 0 (a box) or >= 2"),
        ("bench_pilco", ["--episodes", "-1"], "--episodes must be at least 1, got -1"),
        ("bench_pilco", ["--jobs", "0"], "--jobs must be at least 1, got 0"),
    ],
)
def test_deep_pilco_benchmarks_refuse_bad_counts(name: str, argv: list[str], message: str, capsys) -> None:
    assert exit_code(load_script(name).main, argv) == 2
    assert message in capsys.readouterr().err
