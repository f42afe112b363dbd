"""Checkpoint and resume: a run killed at any moment continues to the same rows as one that never stopped."""

import subprocess

import pandas as pd
from support.cli import killed_train, start_train

TIMED = ["compute_s", "wall_s"]  # measured clocks: the only columns that differ between two runs
ARGS = ["algo=dqn", "algo.hidden_sizes=[32,32]", "backend=twin", "seed=7", "train.episodes=12", "eval.episodes=3"]


def read(run_dir):
    episodes = pd.read_csv(run_dir / "episodes.csv")
    return episodes.drop(columns=TIMED), pd.read_csv(run_dir / "steps.csv"), episodes


def start(run_dir, cwd) -> subprocess.Popen:
    return start_train(ARGS, run_dir, cwd)


def test_sigkill_mid_episode_then_resume_gives_the_uninterrupted_rows(train_cli, tmp_path):
    reference_dir, run_dir = tmp_path / "reference", tmp_path / "run"
    reference = start(reference_dir, tmp_path)  # the same seed, never interrupted, running alongside
    assert killed_train(ARGS, run_dir, tmp_path, after_step_rows=4 * 10 + 3) == 43  # 3 steps into the fifth episode
    finished = len(pd.read_csv(run_dir / "episodes.csv"))
    assert finished == 4 and len(pd.read_csv(run_dir / "steps.csv")) == 43  # a partial episode on disk
    assert train_cli([f"resume={run_dir}"]) == 0  # in this process: quicker, same code path
    _, err = reference.communicate(timeout=120)
    assert reference.returncode == 0, err
    expected_episodes, expected_steps, _ = read(reference_dir)
    episodes, steps, raw = read(run_dir)
    pd.testing.assert_frame_equal(episodes, expected_episodes)
    pd.testing.assert_frame_equal(steps, expected_steps)
    assert (raw["wall_s"].diff().dropna() > 0).all()  # the restored clock keeps counting up
    diagnostics = [(d / "diagnostics.jsonl").read_text() for d in (run_dir, reference_dir)]
    assert diagnostics[0] == diagnostics[1]  # DQN's losses too: the same updates on the same batches

    setup = pd.read_csv(run_dir / "setup.csv")  # one row per process, kept across the resume
    assert list(setup["session"]) == [0, 1] and list(setup["resumed_at"]) == [0, finished]
    assert list(setup["compile_cache"]) == ["none", "none"] and (setup["compile_s"] == 0.0).all()
    assert (setup["setup_s"] > 0).all() and pd.to_datetime(setup["started_at"]).is_monotonic_increasing

    before = [(run_dir / name).read_bytes() for name in ("episodes.csv", "steps.csv", "setup.csv")]
    assert train_cli([f"resume={run_dir}"]) == 0  # resuming a finished run changes nothing
    assert [(run_dir / name).read_bytes() for name in ("episodes.csv", "steps.csv", "setup.csv")] == before


def test_resume_refuses_config_changes(run_train, tmp_path):
    (tmp_path / "run" / ".hydra").mkdir(parents=True)
    (tmp_path / "run" / ".hydra" / "config.yaml").write_text("seed: 0\n")
    result = run_train([f"resume={tmp_path / 'run'}", "algo.lr=0.1"], timeout=60)
    assert result.returncode == 2
    assert "keeps the run's own config" in result.stderr
