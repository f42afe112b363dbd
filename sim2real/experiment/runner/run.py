"""A whole run: training episodes, then test episodes, with CSV rows, checkpoints and progress.

Files in the run dir: ``episodes.csv`` (one row per episode, flushed as it ends), ``steps.csv`` (one row per
iteration), ``diagnostics.jsonl`` (what the agent's ``end_episode`` reported, one JSON object per training
episode), ``checkpoint.pt`` (after every episode; on a simulator at most every ``output.checkpoint_every_s``
seconds when that is set, and always after the first episode and at the end of each phase), ``setup.csv`` (one
row per process that worked on the run: its set-up and compile time, :mod:`sim2real.experiment.runner.setup`).
Before the first episode of each process the agent's :meth:`~sim2real.agents.base.Preparable.prepare` runs
(compiling), so no episode's ``compute_s`` holds it. :func:`run_training` continues from the checkpoint when asked
to resume; an interruption (Ctrl-C, :class:`~sim2real.robots.base.RobotUnavailable`) keeps every checkpointed
episode (on a robot: every finished one), drops the rest and raises :class:`RunStopped`. So does a stop signal
(SIGTERM, SIGHUP: :mod:`sim2real.core.stopping`) and a run dir that can no longer be written (a full disk): the
temporary checkpoint is removed and the files are cut back to the last checkpoint, so the run resumes exactly once
there is space (or, when no episode had been recorded, starts again).

One process per run dir: :func:`run_training` claims the run dir
(:func:`~sim2real.experiment.runner.rundir.claim_run_dir`) for its whole life, and a fresh start refuses a run dir
that already holds a run. Resuming checks everything before it changes anything: a checkpoint that cannot be read
or belongs to another run, CSV files shorter than the checkpoint recorded, or finished rows without a checkpoint
stop with :class:`CannotResume` and leave every file as it was. A run whose episodes.csv was written before the
ground-truth columns (``true_reward``, ``false_pos``, ``false_neg``) existed is resumed in its own format: its
header is kept and the new columns are left out.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from sim2real.agents.base import Agent, Preparation, prepare_agent
from sim2real.core.stopping import stop_reason
from sim2real.envs.capabilities import runs_on_wall_clock
from sim2real.experiment.runformat.checkpoint import CheckpointError, RunPosition, load_checkpoint, save_checkpoint
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, GROUND_TRUTH_COLUMNS, STEP_COLUMNS, episode_row
from sim2real.experiment.runformat.layout import APPENDED_LOGS, DIAGNOSTICS_JSONL, RunDir
from sim2real.experiment.runformat.tables import (
    CsvTable,
    JsonLines,
    RunFileWriteError,
    TableError,
    finished_rows,
    resumable_columns,
    truncate_file,
    writing,
)
from sim2real.experiment.runner.episode import run_episode
from sim2real.experiment.runner.progress import Progress
from sim2real.experiment.runner.rundir import RunExists, claim_run_dir
from sim2real.experiment.runner.seeding import capture_rng, restore_rng
from sim2real.experiment.runner.setup import SetupClock, append_setup_row, next_session, setup_row
from sim2real.robots.base import RobotUnavailable

log = logging.getLogger("sim2real.train")

#: exit code of a run stopped by its surroundings (the robot unavailable, the run dir no longer writable)
STOPPED_EXIT = 3
#: finished rows a run dir can hold without any checkpoint when its process was killed between writing the first
#: episode's row and its first checkpoint; more mean the checkpoint was lost, and resume refuses
UNCHECKPOINTED_ROWS = 1


@dataclass(frozen=True)
class RunSpec:
    """What to run and how to label it.

    Attributes:
        run_dir: where the CSVs and the checkpoint go.
        train_episodes: training episodes (explore and learn).
        eval_episodes: test episodes of the greedy policy afterwards, each a one-episode test.
        seed: the run's seed (seeds the env's first reset; the caller seeds the global generators).
        labels: the ``algo``, ``case``, ``backend`` and ``seed`` columns.
        optimal_reward: the oracle's optimum of the case, for the ``optimal_reward`` column.
        progress: show progress per episode; ``log_every``: plain-line interval without a terminal.
        checkpoint_every_s: on a backend that does not measure time (a simulator), seconds of wall clock at least
            between checkpoints (0: after every episode); see :func:`_checkpoint_due`.
    """

    run_dir: Path
    train_episodes: int
    eval_episodes: int
    seed: int
    labels: dict[str, Any]
    optimal_reward: float
    progress: bool = True
    log_every: int = 10
    checkpoint_every_s: float = 0.0


class RunStopped(RuntimeError):
    """The run stopped before its end; finished episodes are saved.

    Attributes:
        reason: what stopped it (no resume hint).
        exit_code: for the CLI (128 + the signal's number for a stop signal: 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP;
            3 robot unavailable or run dir no longer writable).
        episodes_kept: finished episodes on disk (0: nothing was recorded).
    The message is the reason, what was kept and the resume command.
    """

    def __init__(self, message: str, exit_code: int, *, reason: str = "", episodes_kept: int = 0) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.reason = reason or message
        self.episodes_kept = episodes_kept


class CannotResume(RuntimeError):
    """``resume`` cannot continue this run exactly; nothing in the run dir was changed. The message says why."""


__all__ = ["CannotResume", "RunExists", "RunSpec", "RunStopped", "run_training"]


def _phases(spec: RunSpec) -> list[tuple[str, int]]:
    return [("train", spec.train_episodes), ("test", spec.eval_episodes)]


@dataclass
class RunFiles:
    """The open output files of a run."""

    episodes: CsvTable
    steps: CsvTable
    diagnostics: JsonLines

    def at_sizes(self, position: RunPosition) -> RunPosition:
        """``position`` with the files' current byte sizes (what a checkpoint records to cut them back to)."""
        return dataclasses.replace(
            position,
            episodes_bytes=self.episodes.size_bytes(),
            steps_bytes=self.steps.size_bytes(),
            diagnostics_bytes=self.diagnostics.size_bytes(),
        )

    def close(self) -> None:
        for file in (self.episodes, self.steps, self.diagnostics):
            file.close()


def _sizes(position: RunPosition) -> tuple[int, int, int]:
    """Checkpointed sizes of episodes.csv, steps.csv and diagnostics.jsonl, bytes."""
    return position.episodes_bytes, position.steps_bytes, position.diagnostics_bytes


def _open_files(run_dir: Path, position: RunPosition | None) -> RunFiles:
    """New files (``position`` None) or the existing ones cut back to ``position``'s sizes."""
    sizes = (None, None, None) if position is None else _sizes(position)
    paths = RunDir(run_dir)
    return RunFiles(
        CsvTable(paths.episodes_csv, EPISODE_COLUMNS, resume_bytes=sizes[0], optional=GROUND_TRUTH_COLUMNS),
        CsvTable(paths.steps_csv, STEP_COLUMNS, resume_bytes=sizes[1]),
        JsonLines(paths.diagnostics_jsonl, resume_bytes=sizes[2]),
    )


def _truncate_files(run_dir: Path, position: RunPosition) -> None:
    for name, size in zip(APPENDED_LOGS, _sizes(position), strict=True):
        if (run_dir / name).exists():
            truncate_file(run_dir / name, size)


def _check_files(run_dir: Path, position: RunPosition) -> None:
    """Every output file must hold at least what the checkpoint recorded (cutting back is fine, rows missing not)."""
    for name, size in zip(APPENDED_LOGS, _sizes(position), strict=True):
        path = run_dir / name
        if not path.exists():
            if name == DIAGNOSTICS_JSONL and size == 0:  # a checkpoint from before diagnostics.jsonl existed
                continue
            raise CannotResume(
                f"{path} is missing, but the checkpoint recorded {size} bytes of it: its rows are lost, so the run "
                "cannot continue exactly. Nothing was changed"
            )
        if path.stat().st_size < size:
            raise CannotResume(
                f"{path} has {path.stat().st_size} bytes, but the checkpoint recorded {size}: rows are missing, so "
                "the run cannot continue exactly. Nothing was changed"
            )
    _check_headers(run_dir)


def _check_headers(run_dir: Path) -> None:
    """The CSV files must have this version's header; episodes.csv may lack the ground-truth columns (a run
    started before they existed goes on without them, see the module docstring)."""
    paths = RunDir(run_dir)
    tables = ((paths.episodes_csv, EPISODE_COLUMNS, GROUND_TRUTH_COLUMNS), (paths.steps_csv, STEP_COLUMNS, ()))
    for path, columns, optional in tables:
        try:
            header = resumable_columns(path, columns, optional)
        except TableError as err:
            raise CannotResume(f"{err}. Nothing was changed") from err
        if left_out := [c for c in columns if c not in header]:
            log.warning("%s was written before the columns %s existed: the resumed run goes on without them",
                        path, ", ".join(left_out))  # fmt: skip


def _restore(spec: RunSpec, env: gym.Env, agent: Agent, checkpoint: dict[str, Any]) -> None:
    """Put the agent and the generators back where the checkpoint left them (nothing is written)."""
    path = RunDir(spec.run_dir).checkpoint
    labels = checkpoint.get("labels")
    if labels is not None and {k: labels.get(k) for k in spec.labels} != dict(spec.labels):
        raise CheckpointError(f"{path} belongs to another run ({labels}); this run is {dict(spec.labels)}")
    try:
        agent.load_state_dict(checkpoint["agent"])
        restore_rng(env, checkpoint["rng"])
    except (KeyError, TypeError, ValueError, AttributeError, RuntimeError) as err:
        raise CheckpointError(
            f"{path} does not fit this run's agent (algo {spec.labels.get('algo')}): {type(err).__name__}: {err}. "
            "Was it written by another run?"
        ) from err


def _start(spec: RunSpec, env: gym.Env, agent: Agent, resume: bool) -> tuple[RunPosition, RunFiles]:
    """Open the files and the position: fresh, or from the checkpoint (restoring agent and RNG states).

    Raises:
        CannotResume: resuming is not exact (see the module docstring); nothing was changed.
    """
    try:
        checkpoint = load_checkpoint(spec.run_dir) if resume else None
        if checkpoint is not None:
            _restore(spec, env, agent, checkpoint)
    except CheckpointError as err:
        raise CannotResume(f"{err}. Nothing was changed") from err
    if checkpoint is None:
        paths = RunDir(spec.run_dir)
        rows = finished_rows(paths.episodes_csv) if resume else 0
        if rows > UNCHECKPOINTED_ROWS:
            raise CannotResume(
                f"{paths.checkpoint} is missing, but {paths.episodes_csv} holds {rows} "
                "finished episode(s): without the checkpoint the agent's state is lost and the run cannot continue "
                "exactly (starting again would redo and overwrite them). Nothing was changed; to start again, move "
                f"{spec.run_dir} aside (its rows stay readable there) and run the command again"
            )
        if rows:  # killed between the first episode's row and its checkpoint: that row goes, as any unsaved one
            log.warning("%s: the first episode's row was written but its checkpoint was not (the run was killed in "
                        "between): it is dropped and the run starts from the first episode", spec.run_dir)  # fmt: skip
        elif resume:
            log.info("%s: no episode had finished and there is no checkpoint: starting from the first episode",
                     spec.run_dir)  # fmt: skip
        files = _open_files(spec.run_dir, None)
        fresh = files.at_sizes(RunPosition())
        _skip_finished_phases(fresh, spec)  # a test-only run (zero-shot transfer) starts in the test phase
        return fresh, files
    position: RunPosition = checkpoint["position"]
    _check_files(spec.run_dir, position)
    RunDir(spec.run_dir).checkpoint_tmp.unlink(missing_ok=True)  # a checkpoint write cut short by a kill
    RunDir(spec.run_dir).diagnostics_jsonl.touch()  # a checkpoint from before diagnostics.jsonl existed: create it
    return position, _open_files(spec.run_dir, position)


def _advance(position: RunPosition, spec: RunSpec) -> None:
    """Move ``position`` past the finished episode (to the next phase, or ``done``)."""
    position.episode += 1
    _skip_finished_phases(position, spec)


def _skip_finished_phases(position: RunPosition, spec: RunSpec) -> None:
    """Move ``position`` on to the next phase (or ``done``) while its phase has no episodes left."""
    lengths = dict(_phases(spec))
    while position.phase != "done" and position.episode >= lengths[position.phase]:
        position.phase = "test" if position.phase == "train" else "done"
        position.episode = 0


def _stop(spec: RunSpec, files: RunFiles, start: RunPosition, reason: str, code: int) -> RunStopped:
    """Close the files, cut them back to the last checkpoint (or to ``start``: dropping the partial episode) and
    build the error. The checkpoint on disk is the truth: it may be newer than the loop's last in-memory state.
    Works on a full disk: closing may fail to flush (what did not reach the disk is cut back anyway), cutting back
    and removing the temporary checkpoint free space."""
    with contextlib.suppress(OSError):
        files.close()
    with contextlib.suppress(OSError):
        RunDir(spec.run_dir).checkpoint_tmp.unlink(missing_ok=True)
    try:
        checkpoint = load_checkpoint(spec.run_dir)
    except CheckpointError:  # cannot happen for a checkpoint this process wrote; keep what the loop started from
        checkpoint = None
    position = checkpoint["position"] if checkpoint else start
    try:
        _truncate_files(spec.run_dir, position)
    except OSError as err:  # a disk gone read-only: resume cuts the files back to the checkpoint instead
        log.warning("could not cut the run files back to the last checkpoint (%s); resume does it", err)
    kept = _episodes_done(spec, position)
    what = f"the {kept} finished episode(s) are kept" if kept else "no episode had finished"
    message = f"{reason}; {what}. Continue with: sim2real-train resume={spec.run_dir}"
    return RunStopped(message, code, reason=reason, episodes_kept=kept)


def _checkpoint_due(*, every: float, saved: float | None, phase_ended: bool) -> bool:
    """Whether to checkpoint after this episode: always when ``every`` is 0, after this process's first episode
    (``saved`` None) and at the end of a phase; else once ``every`` seconds have passed since ``saved``."""
    return every <= 0 or saved is None or phase_ended or time.perf_counter() - saved >= every


def _episodes_done(spec: RunSpec, position: RunPosition) -> int:
    """Episodes finished before ``position`` (training and test)."""
    if position.phase == "done":
        return spec.train_episodes + spec.eval_episodes
    return position.episode + (spec.train_episodes if position.phase == "test" else 0)


def run_training(
    spec: RunSpec, env: gym.Env, agent: Agent, resume: bool = False, *, setup: SetupClock | None = None
) -> RunPosition:
    """Run (or continue) the whole run; returns the final position (phase ``done``).

    ``setup``: when this process's set-up began (the caller starts it before building env and agent); None: now.

    Raises:
        RunDirRefused: another process holds the run dir, or a fresh start (``resume`` False) into a run dir that
            holds a run, or one that cannot be written (nothing was changed).
        CannotResume: ``resume`` cannot continue exactly (nothing was changed).
        RunStopped: on a stop signal (Ctrl-C: exit code 130, SIGTERM 143, SIGHUP 129), when the robot becomes
            unavailable or the run dir can no longer be written (exit code 3).
    """
    clock = setup or SetupClock.start()
    with claim_run_dir(spec.run_dir, resume=resume):
        return _run_locked(spec, env, agent, resume, clock)


def _finish_setup(spec: RunSpec, agent: Agent, *, resume: bool, clock: SetupClock, position: RunPosition) -> None:
    """The agent's set-up work (compiling), then this process's row in setup.csv, just before its first episode.
    Only where a training episode is ahead: a test-only run (zero-shot, or resumed past its training) never learns,
    so it compiles nothing."""
    preparation = prepare_agent(agent) if position.phase == "train" else Preparation()
    path = RunDir(spec.run_dir).setup_csv
    row = setup_row(
        clock=clock,
        session=next_session(path, resume=resume),
        resumed_at=_episodes_done(spec, position),
        preparation=preparation,
    )
    with writing(path):  # a full disk: reported as the other run files are
        append_setup_row(path, row)


def _run_locked(spec: RunSpec, env: gym.Env, agent: Agent, resume: bool, clock: SetupClock) -> RunPosition:
    position, files = _start(spec, env, agent, resume)
    if resume:
        log.info("continuing the run in %s at %s episode %d", spec.run_dir, position.phase, position.episode)
    start = dataclasses.replace(position)
    total = spec.train_episodes + spec.eval_episodes
    progress = Progress(total, _episodes_done(spec, position), spec.progress, spec.log_every)
    every = 0.0 if runs_on_wall_clock(env) else spec.checkpoint_every_s  # a robot's episodes: every one kept
    saved: float | None = None  # when this process last wrote a checkpoint (time.perf_counter)
    try:
        if position.phase != "done":
            _finish_setup(spec, agent, resume=resume, clock=clock, position=position)
        while position.phase != "done":
            phase, episode = position.phase, position.episode
            first = (phase, episode) == ("train" if spec.train_episodes else "test", 0)
            seed = spec.seed if first else None  # the run's first episode seeds the environment

            def on_step(row: dict[str, Any], phase: str = phase, episode: int = episode) -> None:
                files.steps.write({"episode": episode, "phase": phase, **row})

            result = run_episode(env, agent, learn=phase == "train", seed=seed, on_step=on_step)
            position.compute_s += result.compute_s
            position.exec_s += result.exec_s
            position.wall_s += result.compute_s + result.exec_s
            files.episodes.write(
                episode_row(
                    episode=episode,
                    phase=phase,
                    reward=result.reward,
                    truth=result.truth,
                    optimal_reward=spec.optimal_reward,
                    n_iterations=result.n_iterations,
                    failed_moves=result.failed_moves,
                    compute_s=result.compute_s,
                    exec_s=result.exec_s,
                    reset_s=result.reset_s,
                    wall_s=position.wall_s,
                    labels=spec.labels,
                )
            )
            if phase == "train":
                files.diagnostics.write({"phase": phase, "episode": episode, **result.diagnostics})
            position = files.at_sizes(position)
            _advance(position, spec)
            if _checkpoint_due(every=every, saved=saved, phase_ended=position.phase != phase):
                save_checkpoint(spec.run_dir, position, agent.state_dict(), capture_rng(env), spec.labels)
                saved = time.perf_counter()
            progress.update(phase, episode, result.reward, position.compute_s, position.exec_s)
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM / SIGHUP through the programs' handler
        reason, code = stop_reason(err)
        raise _stop(spec, files, start, reason, code) from None
    except RobotUnavailable as err:
        raise _stop(spec, files, start, f"the robot is unavailable: {err}", STOPPED_EXIT) from err
    except RunFileWriteError as err:  # a full disk, a read-only one: the files are cut back to the last checkpoint
        raise _stop(spec, files, start, str(err), STOPPED_EXIT) from None
    finally:
        progress.close()
    files.close()
    return position
