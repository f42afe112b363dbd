"""``sim2real-train``: compose the config with Hydra, build env and agent, run, write CSVs and checkpoints.

Usage::

    sim2real-train                                   # the defaults (conf/config.yaml)
    sim2real-train algo=dqn case=1v1 backend=twin seed=3 train.episodes=100
    sim2real-train -m algo=dqn algo.lr=0.001,0.01,0.1 'seed=range(7)'
    sim2real-train -m hydra/launcher=joblib algo.lr=0.001,0.01 'seed=range(4)'
    sim2real-train resume=outputs/runs/2026-12-13/10-00-00_dqn_1v2_sim_s0
    sim2real-train algo=dqn backend=twin gap=mild transfer.mode=finetune transfer.source=<sim run dir>

Config becomes objects in :mod:`sim2real.experiment.factory`; this module is the command line around it
(composition, resume, exit codes).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from sim2real.apps.guard import record_refused_job
from sim2real.apps.launch import CONFIG_ERROR_EXIT, ROBOT_UNAVAILABLE_EXIT, launch
from sim2real.experiment.config.schema import TrainConfig, register_configs
from sim2real.experiment.factory import RunSetupError
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.runconfig import RunConfigError, read_run_config
from sim2real.experiment.runner.rundir import RunDirInUse, discard_unrecorded, hold_run_dir
from sim2real.robots.base import RobotUnavailable

log = logging.getLogger("sim2real.train")

#: keys that ``resume=<run dir>`` may override (they change what is printed, not what is computed)
RESUME_OVERRIDABLE = ("output.", "torch_threads", "torch_flush_denormal")


def _robot_unavailable(err: RobotUnavailable, run_dir: Path | None) -> int:
    then = f"; then: sim2real-train resume={run_dir}" if run_dir else "; nothing was recorded"
    print(f"sim2real-train: the robot is unavailable (while setting up): {err}{then}", file=sys.stderr)
    return ROBOT_UNAVAILABLE_EXIT


def _fail(message: str, kind: str = "configuration error") -> NoReturn:
    print(f"sim2real-train: {kind}: {message}", file=sys.stderr)
    sys.exit(CONFIG_ERROR_EXIT)


def _absolute_map_path(cfg: DictConfig, run_dir: Path) -> None:
    """Store a relative ``arena.map_yaml`` as an absolute path (in ``cfg`` and ``.hydra/config.yaml``), so that
    resuming or plotting from another directory finds the map."""
    map_yaml = OmegaConf.select(cfg, "arena.map_yaml", throw_on_missing=False)
    if not isinstance(map_yaml, str) or map_yaml in ("", "???") or os.path.isabs(os.path.expanduser(map_yaml)):
        return
    absolute = os.path.abspath(os.path.expanduser(map_yaml))
    with open_dict(cfg):
        cfg.arena.map_yaml = absolute
    saved = RunDir(run_dir).config_yaml
    if saved.is_file():
        stored = OmegaConf.load(saved)
        OmegaConf.update(stored, "arena.map_yaml", absolute, force_add=True)
        OmegaConf.save(stored, saved)


def _refuse_job(message: str, run_dir: Path) -> None:
    """One job of a ``-m`` sweep cannot run: report it, leave nothing behind, let the other jobs run."""
    hydra_cfg = HydraConfig.get()
    where = f"job {hydra_cfg.job.num} ({' '.join(hydra_cfg.overrides.task)})"
    print(f"sim2real-train: configuration error: {where}: {message}; the other jobs run", file=sys.stderr)
    record_refused_job(Path(hydra_cfg.sweep.dir), int(hydra_cfg.job.num), f"{where}: {message}")


@hydra.main(version_base="1.3", config_path="pkg://sim2real.conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    from sim2real.experiment.runner.run import CannotResume, RunExists

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        if cfg.resume is not None:
            raise RunSetupError("resume=<run dir> takes no other overrides and no -m: sim2real-train resume=<run dir>")
        _absolute_map_path(cfg, run_dir)
        code = launch(cfg, run_dir, resume=False)
    except (RunDirInUse, RunExists, CannotResume) as err:  # another run's dir: touch nothing
        if multirun:
            return _refuse_job(str(err), run_dir)
        _fail(str(err), "refused")
    except RunSetupError as err:
        discard_unrecorded(run_dir)
        if multirun:
            return _refuse_job(str(err), run_dir)
        _fail(str(err))
    except RobotUnavailable as err:  # while connecting, before the first episode
        discard_unrecorded(run_dir)
        code = _robot_unavailable(err, None)
    if code:
        sys.exit(code)


def _resume_target(args: Sequence[str]) -> str | None:
    values = [a.split("=", 1)[1] for a in args if a.startswith("resume=")]
    return values[-1] if values and values[-1] not in ("", "null") else None


def _load_saved_config(config_file: Path, extra: list[str]) -> DictConfig:
    """The run's own config (the schema supplies keys an older run's config lacks), with ``extra`` overrides."""
    run_dir = config_file.parent.parent
    try:
        saved = OmegaConf.merge(OmegaConf.structured(TrainConfig), read_run_config(run_dir))
        return OmegaConf.merge(saved, OmegaConf.from_dotlist(extra))  # type: ignore[return-value]
    except RunConfigError as err:
        _fail(f"resume={run_dir}: {err}")
    except (OmegaConfBaseException, ValueError, TypeError) as err:
        _fail(f"resume={run_dir}: {config_file} is not a readable sim2real config: {str(err).splitlines()[0]}")


def resume_run(run_dir: Path, overrides: Sequence[str]) -> int:
    """Continue the run in ``run_dir`` with its own saved config (``.hydra/config.yaml``)."""
    from sim2real.experiment.runner.run import CannotResume

    config_file = RunDir(run_dir).config_yaml
    if not config_file.is_file():
        _fail(f"resume={run_dir}: {config_file} does not exist (is it a sim2real-train run dir?)")
    extra = [o for o in overrides if not o.startswith("resume=")]
    if bad := [o for o in extra if not o.startswith(RESUME_OVERRIDABLE)]:
        _fail(f"resume={run_dir} keeps the run's own config; only {list(RESUME_OVERRIDABLE)} may change, not {bad}")
    try:
        with hold_run_dir(run_dir):  # before anything is read or written: a second process is refused here
            cfg = _load_saved_config(config_file, extra)
            logging.basicConfig(
                level=logging.INFO,
                format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s",
                # delay: train.log is opened at the first record, so a refused resume leaves it as it was
                handlers=[
                    logging.StreamHandler(sys.stdout),
                    logging.FileHandler(RunDir(run_dir).train_log, delay=True),
                ],
            )
            return launch(cfg, run_dir, resume=True)
    except (RunDirInUse, CannotResume) as err:
        _fail(f"resume={run_dir}: {err}", "refused")
    except RunSetupError as err:
        _fail(str(err))
    except RobotUnavailable as err:
        return _robot_unavailable(err, run_dir)


def main() -> None:
    """Console entry point: ``resume=<run dir>`` bypasses Hydra's composition, everything else goes through it."""
    # tianshou compiles its GAE / n-step kernels with numba when an algorithm is built: 3-10 s per process that
    # buys nothing for 1-step returns on small batches (bench_dqn: the same compute per episode either way).
    # NUMBA_DISABLE_JIT=0 in the environment turns the compiler back on.
    os.environ.setdefault("NUMBA_DISABLE_JIT", "1")
    register_configs()
    args = sys.argv[1:]
    target = _resume_target(args)
    if target is not None and not any(a in ("-m", "--multirun") for a in args):
        sys.exit(resume_run(Path(target), args))
    _hydra_main()


if __name__ == "__main__":
    main()
