"""What ``sim2real-train`` and ``sim2real-eval`` share: running one configured run under its lock, exit codes."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from omegaconf import DictConfig

from sim2real.experiment.factory import build_run
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runner.rundir import discard_unrecorded, hold_run_dir, recorded_run

log = logging.getLogger("sim2real.train")

CONFIG_ERROR_EXIT = 2  #: a bad value, a refused run dir or resume
ROBOT_UNAVAILABLE_EXIT = 3  #: the runner's RunStopped uses the same code when the robot goes away mid-run


def launch(cfg: DictConfig, run_dir: Path, *, resume: bool, program: str = "sim2real-train") -> int:
    """Validate, build, train and test, holding the run dir's lock throughout; returns the process exit code.

    Raises:
        RunDirInUse, RunExists, CannotResume: refused before anything was changed.
        RunSetupError, RobotUnavailable: while setting up (nothing recorded yet).
    """
    from sim2real.experiment.runner.run import RunExists, RunStopped, run_training
    from sim2real.experiment.runner.setup import SetupClock

    with hold_run_dir(run_dir):
        if not resume and (held := recorded_run(run_dir)):  # before connecting to any robot
            raise RunExists(f"{run_dir} already holds a run ({held}); continue it with resume={run_dir}")
        setup = SetupClock.start()  # set-up: world, backend connection, agent, warm start, restore, compile
        built = build_run(cfg, run_dir)
        if not resume:  # a resumed run says so once its checks have passed (sim2real.experiment.runner.run)
            log.info("starting a run in %s", run_dir)
        try:
            run_training(built.spec, built.env, built.agent, resume=resume, setup=setup)
        except RunStopped as err:
            if resume or err.episodes_kept:
                log.error("%s", err)
                return err.exit_code
            discard_unrecorded(run_dir)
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


def summary_line(episodes_csv: Path) -> str:
    """Mean reward per phase of a finished run, one line."""
    import pandas as pd

    table = pd.read_csv(episodes_csv)
    means = table.groupby("phase")["reward"].mean()
    optimum = table["optimal_reward"].iloc[0] if len(table) else float("nan")
    parts = [f"mean {phase} reward {means[phase]:.2f}" for phase in ("train", "test") if phase in means]
    known = f" (optimum {optimum:g})" if pd.notna(optimum) else ""
    return ", ".join(parts) + f"{known}; episodes in {episodes_csv}"
