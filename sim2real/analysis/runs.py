"""Finding and loading the run directories that ``sim2real-train`` writes.

A run directory holds ``episodes.csv``, ``steps.csv`` (optional for plotting) and ``.hydra/config.yaml`` plus
``.hydra/overrides.yaml``; ``field.json`` (simulated backends: the drawn field and its optima) and ``setup.csv``
(the set-up of each process that worked on the run, measured apart from the episodes) are read when present.
Anything that does not look like a finished or running run (no config, no CSV rows, a header that is not the schema
of :mod:`sim2real.experiment.runformat.columns`; a run from before the ground-truth columns is read with them
unknown) is skipped with a warning naming the file; a run that is still going (its last CSV line half-written) is
read up to its last complete line. Rows that cannot be right are dropped with a warning: duplicated episode indices
(two processes wrote the run; the first row of each is kept) and arena rewards outside 0..n_iterations. A folder
that cannot be read is named in a warning.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from sim2real.envs.gym_task import run_labels
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, GROUND_TRUTH_COLUMNS, STEP_COLUMNS
from sim2real.experiment.runformat.layout import (
    EPISODES_CSV,
    FIELD_RECORD,
    HYDRA_DIR,
    OVERRIDES_YAML,
    SETUP_CSV,
    STEPS_CSV,
)
from sim2real.experiment.runformat.runconfig import RunConfigError, read_run_config
from sim2real.experiment.runformat.tables import TableError, read_table

#: setup.csv columns the analysis reads (seconds of wall time; the file: one row per process that worked on the run)
SETUP_READ = ("session", "setup_s", "compile_s")

#: Columns that must hold numbers in every kept row (rows where they do not are dropped with a warning);
#: ``optimal_reward`` may be empty (a Gymnasium task whose optimum is unknown).
EPISODE_NUMERIC = ("episode", "reward", "n_iterations", "compute_s", "exec_s")
STEP_NUMERIC = ("episode", "t")
#: Columns that identify a row: a second row with the same values is a duplicate.
EPISODE_KEY = ("phase", "episode")
STEP_KEY = ("phase", "episode", "t")


class RunSkipped(Exception):
    """A directory or file that cannot be used; the message names the file and the reason."""


@dataclass(eq=False)
class Run:
    """One training run: its identity, configuration and logged rows.

    Attributes:
        path: the run directory.
        algo, case, backend: ``cfg.algo.name``, ``cfg.case.name``, ``cfg.backend.name`` (a Gymnasium task:
            ``cfg.task.name`` and ``gym``, as in the CSV columns).
        seed: ``cfg.seed``.
        config: the resolved ``.hydra/config.yaml`` as plain Python values.
        overrides: the command-line overrides of this job (``.hydra/overrides.yaml``), e.g. ``algo.lr=0.01``.
        episodes: every row of episodes.csv (train and test phases).
        steps: every row of steps.csv, or None when it is absent or unusable.
        field_record: ``field.json`` (the drawn field and its optima), or None (a real robot, a task, an older run).
        setup: the ``setup.csv`` rows (``session``, ``setup_s``, ``compile_s``), or None for a run written before
            set-up was measured apart (its first episode's ``compute_s`` may then hold a compile).
    """

    path: Path
    algo: str
    case: str
    backend: str
    seed: int
    config: dict[str, Any]
    overrides: tuple[str, ...]
    episodes: pd.DataFrame
    steps: pd.DataFrame | None = None
    variant: tuple[tuple[str, str], ...] = field(default=())
    field_record: dict[str, Any] | None = None
    setup: pd.DataFrame | None = None

    @property
    def train(self) -> pd.DataFrame:
        """Training episodes sorted by episode index."""
        return self.episodes[self.episodes["phase"] == "train"].sort_values("episode").reset_index(drop=True)

    @property
    def test(self) -> pd.DataFrame:
        """Test (greedy evaluation) episodes sorted by episode index."""
        return self.episodes[self.episodes["phase"] == "test"].sort_values("episode").reset_index(drop=True)

    @property
    def optimal_reward(self) -> float | None:
        """The oracle optimum logged with the episodes (None if the column is empty)."""
        values = self.episodes["optimal_reward"].dropna()
        return float(values.iloc[0]) if len(values) else None


def read_csv_table(
    path: Path, columns: tuple[str, ...], numeric: tuple[str, ...], warn: list[str], optional: tuple[str, ...] = ()
) -> pd.DataFrame:
    """:func:`sim2real.experiment.runformat.tables.read_table`, with an unreadable file as :class:`RunSkipped`."""
    try:
        return read_table(path, columns, numeric, warn, optional)
    except TableError as err:
        raise RunSkipped(str(err)) from err


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise RunSkipped(f"{path}: missing") from err
    except (OSError, yaml.YAMLError) as err:
        raise RunSkipped(f"{path}: not readable YAML ({str(err).splitlines()[0]})") from err


def _identity(config: dict[str, Any], episodes: pd.DataFrame, key: str) -> str:
    """``cfg.<key>.name``, else the CSV column of the same name."""
    section = config.get(key)
    if isinstance(section, dict) and section.get("name") is not None:
        return str(section["name"])
    if isinstance(section, str):
        return section
    values = list(episodes[key].dropna().unique()) if key in episodes else []
    if len(values) == 1:
        return str(values[0])
    raise RunSkipped(f"cfg.{key}.name is missing and episodes.csv does not name a single {key}")


def load_run(path: Path, warn: list[str]) -> Run:
    """Load the run in directory ``path``.

    Raises:
        RunSkipped: the directory is not a usable run (the message names the file).
    """
    try:
        config = read_run_config(path)  # resolved: a multirun's key=${seed} overrides are saved as given
    except RunConfigError as err:
        raise RunSkipped(str(err)) from err
    overrides_file = path / OVERRIDES_YAML
    overrides = _read_yaml(overrides_file) if overrides_file.exists() else []
    episodes_file = path / EPISODES_CSV
    if not episodes_file.exists():
        raise RunSkipped(f"{episodes_file}: missing (the run has not finished an episode)")
    episodes = read_csv_table(episodes_file, EPISODE_COLUMNS, EPISODE_NUMERIC, warn, GROUND_TRUTH_COLUMNS)
    episodes = _drop_duplicates(episodes, EPISODE_KEY, episodes_file, warn)
    if _is_arena_run(config):
        episodes = _drop_impossible_rewards(episodes, episodes_file, warn)
    if episodes.empty:
        raise RunSkipped(f"{episodes_file}: no complete episode rows yet")
    try:
        algo, case, backend = (_identity(config, episodes, key) for key in ("algo", "case", "backend"))
    except RunSkipped as err:
        raise RunSkipped(f"{path}: {err}") from err
    task = config.get("task")
    if isinstance(task, dict) and task.get("env_id"):  # a Gymnasium task, not the arena
        case, backend = run_labels(task=str(task.get("name")), env_id=task["env_id"], case=case, backend=backend)
    seed = config.get("seed", episodes["seed"].iloc[0] if "seed" in episodes else 0)
    return Run(
        path=path,
        algo=algo,
        case=case,
        backend=backend,
        seed=int(seed) if pd.notna(seed) else 0,
        config=config,
        overrides=tuple(str(o) for o in (overrides or [])),
        episodes=episodes,
        steps=_load_steps(path / STEPS_CSV, warn),
        field_record=_load_field(path / FIELD_RECORD, warn),
        setup=_load_setup(path / SETUP_CSV, warn),
    )


def _load_field(path: Path, warn: list[str]) -> dict[str, Any] | None:
    """``field.json`` as a mapping; None when absent, or unreadable (with a warning)."""
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        warn.append(f"{path}: not readable JSON ({err}); the run is judged against its logged optimum")
        return None
    return record if isinstance(record, dict) else None


def _load_setup(path: Path, warn: list[str]) -> pd.DataFrame | None:
    """The set-up rows of ``setup.csv`` (the columns of :data:`SETUP_READ`); None when absent or unusable."""
    if not path.exists():
        return None
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as err:
        warn.append(f"{path}: not a readable CSV ({err}); its set-up time is left out")
        return None
    if missing := [c for c in SETUP_READ if c not in table]:
        warn.append(f"{path}: lacks the columns {missing}; its set-up time is left out")
        return None
    values = table[list(SETUP_READ)].apply(pd.to_numeric, errors="coerce")
    return values.dropna().reset_index(drop=True)


def _drop_duplicates(table: pd.DataFrame, key: tuple[str, ...], path: Path, warn: list[str]) -> pd.DataFrame:
    """Keep the first row of each ``key``; a second one means two processes wrote the run (or it was copied)."""
    duplicated = table.duplicated(list(key), keep="first")
    if duplicated.any():
        first = table[duplicated].iloc[0]
        where = ", ".join(f"{k} {first[k]}" for k in key)
        warn.append(
            f"{path}: {int(duplicated.sum())} row(s) repeat an earlier ({', '.join(key)}), first at {where}; kept "
            "the first of each (did two processes write this run?)"
        )
        table = table[~duplicated].reset_index(drop=True)
    return table


def _is_arena_run(config: dict[str, Any]) -> bool:
    """A run of the arena problem (rewards 0/1 per iteration), not of a Gymnasium task (``task.env_id`` set)."""
    task = config.get("task")
    return not (isinstance(task, dict) and task.get("env_id"))


def _drop_impossible_rewards(table: pd.DataFrame, path: Path, warn: list[str]) -> pd.DataFrame:
    """Arena episodes earn 0 or 1 per iteration: a reward outside 0..n_iterations is not a real episode."""
    bad = (table["reward"] < 0) | (table["reward"] > table["n_iterations"])
    if bad.any():
        first = table[bad].iloc[0]
        warn.append(
            f"{path}: dropped {int(bad.sum())} row(s) whose reward lies outside 0..n_iterations, first "
            f"{first['phase']} episode {first['episode']:g}: reward {first['reward']:g} of {first['n_iterations']:g}"
        )
        table = table[~bad].reset_index(drop=True)
    return table


def _load_steps(path: Path, warn: list[str]) -> pd.DataFrame | None:
    if not path.exists():
        return None
    try:
        steps = read_csv_table(path, STEP_COLUMNS, STEP_NUMERIC, warn)
    except RunSkipped as err:
        warn.append(f"{err} (trajectories of this run are unavailable)")
        return None
    return _drop_duplicates(steps, STEP_KEY, path, warn)


def candidate_dirs(root: Path, skip: Iterable[Path] = (), warn: list[str] | None = None) -> list[Path]:
    """Directories under ``root`` (itself included) that hold ``episodes.csv`` or a ``.hydra`` folder.

    A folder that cannot be listed (permissions, a broken mount) adds a warning to ``warn`` instead of being
    passed over in silence.
    """
    skipped = [s.resolve() for s in skip]

    def unreadable(err: OSError) -> None:
        if warn is not None:
            warn.append(f"{err.filename}: cannot be read ({err.strerror}); runs inside it are skipped")

    found = set()
    for folder, subfolders, names in os.walk(root, onerror=unreadable):
        here = Path(folder)
        if any(here.resolve().is_relative_to(s) for s in skipped):
            subfolders.clear()
            continue
        if EPISODES_CSV in names or (HYDRA_DIR in subfolders and (here / HYDRA_DIR).is_dir()):
            found.add(here)
    return sorted(found)


def discover_runs(root: Path, warn: list[str], skip: Iterable[Path] = ()) -> list[Run]:
    """Every usable run below ``root``; each skipped directory adds a warning to ``warn``."""
    runs = []
    for directory in candidate_dirs(root, skip, warn):
        try:
            runs.append(load_run(directory, warn))
        except RunSkipped as err:
            warn.append(f"skipped run: {err}")
    return runs
