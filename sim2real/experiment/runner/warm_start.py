"""Warm starts (``algo.init_from=<run dir>``): read an earlier run's record for an agent that can use it.

The run format is read here (:mod:`sim2real.experiment.runformat`); the agent receives plain data through its
``warm_start`` method (Deep PILCO: :meth:`sim2real.agents.pilco.agent.PilcoAgent.warm_start`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim2real.agents.pilco.data import RecordedSteps
from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runformat.columns import STEP_COLUMNS
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.tables import read_table


def read_agent_state(run_dir: Path) -> dict[str, Any] | None:
    """The agent state in ``run_dir``'s checkpoint, or None when it has none (CheckpointError if it is damaged)."""
    payload = load_checkpoint(run_dir)
    return None if payload is None else payload["agent"]


def read_train_steps(run_dir: Path) -> RecordedSteps | None:
    """The train rows of ``run_dir``'s steps table as arrays, episode by episode in time order; None if absent."""
    path = RunDir(run_dir).steps_csv
    if not path.is_file():
        return None
    table = read_table(path, STEP_COLUMNS, ("episode", "t", "est_x", "est_y", "detected", "reward"), warn=[])
    train = table[table["phase"] == "train"].sort_values(["episode", "t"])
    return RecordedSteps(
        episode=train["episode"].to_numpy(dtype=np.int64),
        action=train["action"].to_numpy(dtype=np.int64),
        est_x=train["est_x"].to_numpy(dtype=np.float32),
        est_y=train["est_y"].to_numpy(dtype=np.float32),
        detected=train["detected"].to_numpy(dtype=np.int64),
        reward=train["reward"].to_numpy(dtype=np.float32),
    )


def warm_start(agent: Any, *, init_from: str, init_model: bool) -> None:
    """Give ``agent`` what the run ``init_from`` recorded (its agent state, its train steps).

    Raises:
        ValueError: ``init_from`` is not a directory, or the agent cannot use what the run holds (naming it).
    """
    run = Path(init_from).expanduser()
    if not run.is_dir():
        raise ValueError(f"algo.init_from = {init_from!r} is not a run directory")
    agent.warm_start(
        agent_state=read_agent_state(run), steps=read_train_steps(run), with_model=init_model, source=str(run)
    )
