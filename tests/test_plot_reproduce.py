"""scripts/reproduce_paper.py: the commands it builds (the study itself is run by hand, see docs/results/paper.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "reproduce_paper.py"


@pytest.fixture(scope="module")
def reproduce():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stages_cover_the_study_through_the_joblib_launcher(reproduce, tmp_path: Path) -> None:
    args = reproduce.parse_args(["--seeds", "3", "--episodes", "5", "--jobs", "2", "--out", str(tmp_path)])
    stages = dict(reproduce.stage_commands(args))
    assert list(stages) == ["pilco", "dqn", "dqn_lr_sweep"]
    for stage, command in stages.items():
        assert {"-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "seed=range(3)", "train.episodes=5"} <= set(
            command
        )
        assert f"hydra.sweep.dir={tmp_path / stage}" in command
    assert {"algo=pilco", "case=1v1,1v2", "backend=sim,twin"} <= set(stages["pilco"])
    assert {"algo=dqn,random", "case=1v1,1v2", "backend=sim,twin"} <= set(stages["dqn"])
    assert {"algo.lr=0.01,0.1", "case=1v2"} <= set(stages["dqn_lr_sweep"])  # 0.001 is the preset's, in "dqn"


def test_warm_start_uses_each_seeds_sim_run(reproduce, tmp_path: Path) -> None:
    args = reproduce.parse_args(["--seeds", "2", "--out", str(tmp_path)])
    source = tmp_path / "pilco" / "3_pilco_1v2_sim_s1"
    source.mkdir(parents=True)
    commands = reproduce.warm_commands(args)
    assert len(commands) == 2
    assert (
        f"algo.init_from={source.resolve()}" in commands[1]
        and "backend=twin" in commands[1]
        and "seed=1" in commands[1]
    )
    assert "train.episodes=40" in commands[1]


def test_dry_run_prints_every_command_and_the_total_time(reproduce, tmp_path: Path, capsys) -> None:
    assert reproduce.main(["--dry-run", "--seeds", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count("$ sim2real-train") == 4 and "$ sim2real-plot" in out and "total time:" in out
    assert not any(tmp_path.iterdir())
