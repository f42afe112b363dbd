"""Warm starts (``algo.init_from=<run dir>``): read an earlier run's record for an agent that can use it.

The run format is read here (:mod:`sim2real.experiment.runformat`); the agent receives plain data, a
:class:`~sim2real.agents.base.RecordedRun`, through its optional ``warm_start``
(:class:`~sim2real.agents.base.WarmStartable`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim2real.agents.base import Agent, RecordedRun, WarmStartable
from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runformat.columns import STEP_COLUMNS
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.tables import read_table

#: the steps.csv columns read as numbers (the others, such as ``outcome``, stay as written)
_NUMERIC = ("episode", "t", "est_x", "est_y", "detected", "reward")


def read_agent_state(run_dir: Path) -> dict[str, Any] | None:
    """The agent state in ``run_dir``'s checkpoint, or None when it has none (CheckpointError if it is damaged)."""
    payload = load_checkpoint(run_dir)
    return None if payload is None else payload["agent"]


def read_train_steps(run_dir: Path) -> dict[str, np.ndarray] | None:
    """The train rows of ``run_dir``'s steps table, column by column (arrays of shape (N,)), episode by episode in
    time order; None if the run has no steps table."""
    path = RunDir(run_dir).steps_csv
    if not path.is_file():
        return None
    table = read_table(path, STEP_COLUMNS, _NUMERIC, warn=[])
    train = table[table["phase"] == "train"].sort_values(["episode", "t"])
    return {column: train[column].to_numpy() for column in STEP_COLUMNS}


def warm_start(agent: Agent, *, init_from: str, init_model: bool) -> None:
    """Give ``agent`` what the run ``init_from`` recorded (its agent state, its train steps).

    Raises:
        ValueError: ``init_from`` is not a directory, the agent cannot warm start, or it cannot use what the run
            holds (naming it).
    """
    run = Path(init_from).expanduser()
    if not run.is_dir():
        raise ValueError(f"algo.init_from = {init_from!r} is not a run directory")
    if not isinstance(agent, WarmStartable):
        raise ValueError(f"algo.init_from = {init_from!r}: a {type(agent).__name__} cannot start from another run")
    recorded = RecordedRun(source=str(run), agent_state=read_agent_state(run), steps=read_train_steps(run))
    agent.warm_start(recorded, with_model=init_model)
