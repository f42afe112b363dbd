"""Seeding the data set from an earlier run (``algo.init_from=<run dir>``).

Preferred source: the run's checkpoint (``<run dir>/checkpoint*``), which holds this agent's
:meth:`~sim2real.agents.pilco.agent.PilcoAgent.state_dict` (data set and model) somewhere inside. Fallback for runs
of any algorithm: ``steps.csv`` (train rows). steps.csv has no reset observation, so the state before ``t = 0`` is
the task's nominal start observation, and it has no enemy-slot columns, so only the arena's default state
(x, y, N_E) can be rebuilt from it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from sim2real.agents.pilco.task import PilcoTask


def load_init_run(
    run_dir: str | Path, task: PilcoTask, state_format: str, with_model: bool
) -> tuple[list[dict[str, np.ndarray]], dict[str, Any] | None]:
    """(episodes, model state or None) from an earlier run directory."""
    run = Path(run_dir).expanduser()
    if not run.is_dir():
        raise FileNotFoundError(f"algo.init_from = {str(run_dir)!r} is not a run directory")
    state = _checkpoint_state(run, state_format)
    if state is not None:
        episodes = [{k: np.array(v) for k, v in ep.items()} for ep in state["episodes"]]
        return episodes, (state["model"] if with_model else None)
    if with_model:
        raise ValueError(f"algo.init_model = true but {run} holds no Deep PILCO checkpoint")
    steps = run / "steps.csv"
    if not steps.is_file():
        raise FileNotFoundError(f"algo.init_from = {str(run)!r} has neither a Deep PILCO checkpoint nor steps.csv")
    return episodes_from_steps(pd.read_csv(steps), task), None


def _checkpoint_state(run: Path, state_format: str) -> dict[str, Any] | None:
    candidates = sorted(p for p in run.glob("checkpoint*") if p.is_file())
    candidates += sorted(p for d in run.glob("checkpoint*") if d.is_dir() for p in d.iterdir() if p.is_file())
    for path in reversed(candidates):  # the newest name sorts last (checkpoint.pt before checkpoint_*.pt)
        try:
            obj = torch.load(path, map_location="cpu", weights_only=False)
        except Exception:
            continue
        found = _find_state(obj, state_format)
        if found is not None:
            return found
    return None


def _find_state(obj: Any, state_format: str, depth: int = 0) -> dict[str, Any] | None:
    if isinstance(obj, dict):
        if obj.get("format") == state_format:
            return obj
        if depth < 4:
            for value in obj.values():
                if (found := _find_state(value, state_format, depth + 1)) is not None:
                    return found
    return None


def episodes_from_steps(steps: pd.DataFrame, task: PilcoTask) -> list[dict[str, np.ndarray]]:
    """Rebuild arena transitions from steps.csv train rows: obs = [est_x, est_y, -1 x slots, detected]."""
    if task.start_observation is None:
        raise ValueError("this task has no nominal start observation, so steps.csv transitions cannot be rebuilt")
    n_obs = task.observation_space.shape[0]
    allowed = {0, 1, n_obs - 1}
    if not set(task.state_dims or []) <= allowed:
        raise ValueError(f"steps.csv holds x, y and N_E only; algo.observation_dims = {task.state_dims} needs more")
    train = steps[steps["phase"] == "train"].sort_values(["episode", "t"])
    episodes = []
    for _, rows in train.groupby("episode", sort=True):
        obs_next = np.full((len(rows), n_obs), -1.0, dtype=np.float32)
        obs_next[:, 0] = rows["est_x"].to_numpy()
        obs_next[:, 1] = rows["est_y"].to_numpy()
        obs_next[:, -1] = rows["detected"].to_numpy()
        obs = np.concatenate([task.start_observation[None].astype(np.float32), obs_next[:-1]])
        episodes.append(
            {
                "obs": obs,
                "actions": rows["action"].to_numpy().astype(np.int64),
                "rewards": rows["reward"].to_numpy().astype(np.float32),
                "next_obs": obs_next,
            }
        )
    return episodes
