"""The set-up clock of one process and its row in ``setup.csv``.

Set-up is everything a process does before its first episode: building the world and the backend (connecting to a
robot), the agent, a warm start or a checkpoint restore, and the agent's :meth:`~sim2real.agents.base.Preparable.
prepare` (compiling). It is recorded once per process, apart from every episode's ``compute_s``.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sim2real.agents.base import Preparation
from sim2real.core.clocks import process_cpu_s
from sim2real.experiment.runformat.columns import SETUP_COLUMNS
from sim2real.experiment.runformat.tables import finished_rows, format_cell


@dataclass(frozen=True)
class SetupClock:
    """When a process's set-up began: ``started_at`` (UTC), ``wall`` (``time.perf_counter``, s) and ``cpu``
    (:func:`~sim2real.core.clocks.process_cpu_s`, s)."""

    started_at: datetime
    wall: float
    cpu: float

    @classmethod
    def start(cls) -> SetupClock:
        return cls(datetime.now(UTC), time.perf_counter(), process_cpu_s())


def setup_row(*, clock: SetupClock, session: int, resumed_at: int, preparation: Preparation) -> dict[str, object]:
    """The ``setup.csv`` row of a process whose set-up ends now (just before its first episode)."""
    return {
        "session": session,
        "started_at": clock.started_at.isoformat(timespec="milliseconds"),
        "resumed_at": resumed_at,
        "setup_s": time.perf_counter() - clock.wall,
        "setup_cpu_s": process_cpu_s() - clock.cpu,
        "compile_s": preparation.compile_s,
        "compile_cpu_s": preparation.compile_cpu_s,
        "compile_cache": preparation.compile_cache,
    }


def next_session(path: Path, *, resume: bool) -> int:
    """This process's ``session``: the rows already in ``setup.csv``; a resumed run from before setup.csv
    existed has none, and its first row counts as the first resume (1)."""
    rows = finished_rows(path)
    return rows if rows or not resume else 1


def append_setup_row(path: Path, row: dict[str, object]) -> None:
    """Append ``row`` to ``setup.csv`` (with the header when the file is new or empty) and flush it to the OS."""
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, fieldnames=SETUP_COLUMNS, extrasaction="raise", lineterminator="\n")
        if new:
            writer.writeheader()
        writer.writerow({key: format_cell(value) for key, value in row.items()})
