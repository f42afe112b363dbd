"""What ``sim2real-train`` and ``sim2real-eval`` share: one configured run under its claim, every outcome as one
message and a documented exit code.

Exit codes (``docs/guide/training.md``):

- 0: the run finished.
- 2 (:data:`CONFIG_ERROR_EXIT`): a bad value, a refused run dir or resume; nothing was run or changed.
- 3 (:data:`STOPPED_EXIT`): stopped by its surroundings: the robot became unavailable, or the run dir could no
  longer be written (a full disk, a read-only one). Finished episodes are kept: fix the cause, then resume.
- 128 + the signal's number: stopped by a signal (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP); finished episodes kept.

A stop before the first episode finished (a bad value found while building, the robot gone, a signal, a full disk)
removes what the run wrote, the folders Hydra made for it included: nothing is left to resume, the command is
simply run again.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from sim2real.agents.base import prepare_agent
from sim2real.apps.guard import created_folders, record_job
from sim2real.core.stopping import requested_stop, stop_reason
from sim2real.experiment.factory import BuiltRun, RunSetupError, build_run
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runner.run import STOPPED_EXIT, CannotResume, RunStopped, run_training
from sim2real.experiment.runner.rundir import RunDirRefused, claim_run_dir, discard_unrecorded
from sim2real.robots.base import RobotUnavailable

log = logging.getLogger("sim2real.train")

CONFIG_ERROR_EXIT = 2  #: a bad value, a refused run dir or resume: nothing was run or changed
ROBOT_UNAVAILABLE_EXIT = STOPPED_EXIT  #: the robot went away (while setting up or mid-run)

__all__ = ["CONFIG_ERROR_EXIT", "ROBOT_UNAVAILABLE_EXIT", "STOPPED_EXIT", "launch", "run_fresh"]


def launch(
    cfg: DictConfig | Callable[[], DictConfig],
    run_dir: Path,
    *,
    resume: bool,
    program: str = "sim2real-train",
    created: Sequence[Path] = (),
    extra_files: Sequence[str] = (),
) -> int:
    """Validate, build, train and test, holding the run dir's claim throughout; returns the process exit code.

    ``cfg`` may be a function that makes the config (it runs under the claim). A fresh run stopped before its first
    episode finished removes what it wrote (``extra_files`` too, and the folders in ``created``).

    Raises:
        RunDirRefused, CannotResume: refused before anything was changed.
        RunSetupError, RobotUnavailable, KeyboardInterrupt, OSError: while setting up (nothing recorded yet).
    """
    from sim2real.experiment.runner.setup import SetupClock

    with claim_run_dir(run_dir, resume=resume):  # before connecting to any robot
        setup = SetupClock.start()  # set-up: world, backend connection, agent, warm start, restore, compile
        config = cfg if isinstance(cfg, DictConfig) else cfg()
        built = build_run(config, run_dir)
        if not resume and bool(config.get("compile_only", False)):
            return _compile_only(built, run_dir, program=program, created=created, extra_files=extra_files)
        if not resume:  # a resumed run says so once its checks have passed (sim2real.experiment.runner.run)
            log.info("starting a run in %s", run_dir)
        try:
            run_training(built.spec, built.env, built.agent, resume=resume, setup=setup)
        except RunStopped as err:
            if resume or err.episodes_kept:
                log.error("%s", err)
                return err.exit_code
            discard_unrecorded(run_dir, created=created, extra=extra_files)
            print(
                f"{program}: {err.reason}; no episode had finished, so nothing was recorded (the run dir is "
                "removed): start the run again",
                file=sys.stderr,
            )
            return err.exit_code
        finally:
            built.env.close()
    log.info("finished: %s", summary_line(RunDir(run_dir).episodes_csv))
    return 0


def _compile_only(
    built: BuiltRun, run_dir: Path, *, program: str, created: Sequence[Path], extra_files: Sequence[str]
) -> int:
    """``compile_only=true``: the agent's set-up work (compiling into its cache) and nothing else; the run dir goes."""
    try:
        preparation = prepare_agent(built.agent)
    finally:
        built.env.close()
    discard_unrecorded(run_dir, created=created, extra=extra_files)
    if preparation.compile_cache == "none":
        print(f"{program}: compile_only: this run compiles nothing ({type(built.agent).__name__}, its settings)")
    else:
        print(
            f"{program}: compile_only: compiled in {preparation.compile_s:.1f} s ({preparation.compile_cpu_s:.1f} s "
            f"of CPU; {preparation.compile_cache} cache); no episode was run and no run dir is kept"
        )
    return 0


def run_fresh(
    cfg: DictConfig | Callable[[], DictConfig], run_dir: Path, *, program: str, extra_files: Sequence[str] = ()
) -> int:
    """A fresh run (``sim2real-train``, one job of a ``-m`` sweep, ``sim2real-eval``): the exit code of every
    outcome, with one message; a job of a sweep that cannot run is noted for the sweep's report and returns 0, so
    the other jobs run. ``cfg`` and ``extra_files``: as :func:`launch`."""
    multirun = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    created = [] if multirun else created_folders(run_dir)

    def discard() -> None:
        discard_unrecorded(run_dir, created=created, extra=extra_files)

    try:
        code = launch(cfg, run_dir, resume=False, program=program, created=created, extra_files=extra_files)
    except (RunDirRefused, CannotResume) as err:  # another run's dir: touch nothing
        return _cannot_run(program, "refused", str(err), multirun)
    except RunSetupError as err:
        discard()
        return _cannot_run(program, "configuration error", str(err), multirun)
    except RobotUnavailable as err:  # while connecting, before the first episode
        discard()
        print(f"{program}: the robot is unavailable (while setting up): {err}; nothing was recorded", file=sys.stderr)
        code = STOPPED_EXIT
    except KeyboardInterrupt as err:  # a stop signal while setting up
        discard()
        code = _stopped_while_setting_up(program, err)
    except Exception as err:
        stop = requested_stop(err)
        if stop is None and not isinstance(err, OSError):
            raise
        discard()
        if stop is not None:  # a stop signal that a library's clean-up turned into another error
            code = _stopped_while_setting_up(program, stop)
        else:  # the run dir cannot be written (a full disk, a read-only one) while setting up
            print(f"{program}: cannot set up the run in {run_dir}: {err}; nothing was recorded", file=sys.stderr)
            code = STOPPED_EXIT
    if multirun:
        _note_job(run_dir, skipped=False)
    return code


def _stopped_while_setting_up(program: str, err: KeyboardInterrupt) -> int:
    reason, code = stop_reason(err)
    print(f"{program}: {reason} while setting up; nothing was recorded (the run dir is removed)", file=sys.stderr)
    return code


def _cannot_run(program: str, kind: str, message: str, multirun: bool) -> int:
    """Report a run that could not start; in a sweep, note the job as skipped and let the other jobs run."""
    if not multirun:
        print(f"{program}: {kind}: {message}", file=sys.stderr)
        return CONFIG_ERROR_EXIT
    hydra_cfg = HydraConfig.get()
    where = f"job {hydra_cfg.job.num} ({' '.join(hydra_cfg.overrides.task)})"
    print(f"{program}: {kind}: {where}: {message}; the other jobs run", file=sys.stderr)
    record_job(Path(hydra_cfg.sweep.dir), int(hydra_cfg.job.num), f"{where}: {kind}: {message}", skipped=True)
    return 0


def _note_job(run_dir: Path, *, skipped: bool) -> None:
    hydra_cfg = HydraConfig.get()
    record_job(Path(hydra_cfg.sweep.dir), int(hydra_cfg.job.num), str(run_dir), skipped=skipped)


def summary_line(episodes_csv: Path) -> str:
    """Mean reward per phase of a finished run, one line."""
    import pandas as pd

    table = pd.read_csv(episodes_csv)
    means = table.groupby("phase")["reward"].mean()
    optimum = table["optimal_reward"].iloc[0] if len(table) else float("nan")
    parts = [f"mean {phase} reward {means[phase]:.2f}" for phase in ("train", "test") if phase in means]
    known = f" (optimum {optimum:g})" if pd.notna(optimum) else ""
    return ", ".join(parts) + f"{known}; episodes in {episodes_csv}"
