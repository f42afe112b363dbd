"""docs/guide/tasks.md: the template of a task of your own runs as printed, through the CLI, from a fresh folder."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from support.cli import subprocess_env

PAGE = Path(__file__).resolve().parents[1] / "docs" / "guide" / "tasks.md"


def block_after(marker: str, language: str) -> str:
    """The first fenced ``language`` block after the line ``marker`` of the page."""
    text = PAGE.read_text()
    rest = text.split(f"\n{marker}\n", 1)[1]
    return rest.split(f"```{language}\n", 1)[1].split("\n```", 1)[0] + "\n"


def write_template(folder: Path) -> list[str]:
    """The page's two files in ``folder``; returns the page's commands (one per line)."""
    (folder / "my_conf" / "task").mkdir(parents=True)
    (folder / "my_conf" / "task" / "acrobot.yaml").write_text(block_after("`my_conf/task/acrobot.yaml`:", "yaml"))
    (folder / "my_tasks.py").write_text(block_after("`my_tasks.py`:", "python"))
    commands = block_after(
        "Check that it runs (a few seconds: two short episodes, tiny searches, eager), then train:", "bash"
    )
    return [line for line in commands.splitlines() if line.strip()]


@pytest.mark.e2e
def test_the_template_runs_as_printed(tmp_path):
    smoke, train = write_template(tmp_path)[:2]
    assert "train.episodes=10" in train and "--config-dir my_conf task=acrobot" in train
    env = {**subprocess_env(), "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    proc = subprocess.run(["bash", "-c", smoke], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run_dir,) = (tmp_path / "outputs" / "runs").glob("*/*")
    assert run_dir.name.endswith("_pilco_acrobot_gym_s0")
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes.phase) == ["train", "train", "test"] and set(episodes.case) == {"acrobot"}
    assert (episodes.n_iterations <= 20).all()
    assert episodes.exec_s.tolist() == pytest.approx((0.2 * episodes.n_iterations).tolist())


def test_the_template_model_matches_acrobot(tmp_path):
    """The template's termination is the env's (probability above 1/2 exactly when the env terminates), its reward
    a cost in [-1, 0], and its start sampler the env's reset distribution."""
    write_template(tmp_path)
    spec = importlib.util.spec_from_file_location("my_tasks", tmp_path / "my_tasks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    model = module.acrobot()
    env = gym.make("Acrobot-v1")
    rng = np.random.default_rng(0)
    terminations = 0
    for episode in range(6):  # random torques, and torques along the second joint's speed (they reach the line)
        obs, _ = env.reset(seed=episode)
        for _ in range(500):
            action = int(rng.integers(3)) if episode % 2 else (2 if obs[5] > 0 else 0)
            nxt, _, terminated, truncated, _ = env.step(action)
            row = torch.nn.functional.one_hot(torch.tensor(action), 3).float()
            state, next_state = torch.as_tensor(obs), torch.as_tensor(nxt)
            assert (float(model.termination(state, row, next_state, [])) > 0.5) == terminated
            assert -1.0 <= float(model.reward(state, row, next_state, [])) <= 0.0
            terminations += terminated
            obs = nxt
            if terminated or truncated:
                break
    assert terminations == 3
    starts = model.start(4000, torch.Generator().manual_seed(0)).numpy()
    resets = np.array([env.reset(seed=s)[0] for s in range(4000)])
    np.testing.assert_allclose(starts.mean(0), resets.mean(0), atol=0.01)
    np.testing.assert_allclose(starts.std(0), resets.std(0), atol=0.01)
