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
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from sim2real.apps.launch import CONFIG_ERROR_EXIT, STOPPED_EXIT, launch, run_fresh
from sim2real.apps.logfile import RunLogHandler
from sim2real.apps.signals import program_stops
from sim2real.core.stopping import stop_reason
from sim2real.experiment.config.schema import TrainConfig, register_configs
from sim2real.experiment.factory import RunSetupError
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.runconfig import RunConfigError, read_run_config
from sim2real.experiment.runner.run import CannotResume
from sim2real.experiment.runner.rundir import RunDirRefused, claim_run_dir
from sim2real.robots.base import RobotUnavailable

log = logging.getLogger("sim2real.train")

#: keys that ``resume=<run dir>`` may override (they change what is printed, not what is computed)
RESUME_OVERRIDABLE = ("output.", "torch_threads", "torch_flush_denormal")
#: a real robot's connection keys, which ``resume=`` may change too (a robot back on another address, a slower
#: network): where the robot is and how long to wait for it, never what the run learns
RESUME_CONNECTION_KEYS = tuple(
    f"backend.{key}"
    for key in (
        "host",
        "port",
        "connect_timeout_s",
        "reconnect_initial_s",
        "reconnect_factor",
        "reconnect_max_s",
        "reconnect_budget_s",
        "scan_timeout_s",
        "pose_timeout_s",
        "cancel_timeout_s",
    )
)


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


@hydra.main(version_base="1.3", config_path="pkg://sim2real.conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if cfg.resume is not None:  # main() sends resume=<run dir> past Hydra; here only with -m
        _fail("resume=<run dir> continues one run and takes no -m: sim2real-train resume=<run dir>")
    _absolute_map_path(cfg, run_dir)
    if code := run_fresh(cfg, run_dir, program="sim2real-train"):
        sys.exit(code)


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


def _check_resume_overrides(run_dir: Path, extra: Sequence[str]) -> None:
    """``resume=`` may change what is printed and where the robot is, never what is learnt."""
    keys = [o.split("=", 1)[0] for o in extra]
    allowed = [k for k in keys if k.startswith(RESUME_OVERRIDABLE) or k in RESUME_CONNECTION_KEYS]
    if bad := [o for o, k in zip(extra, keys, strict=True) if k not in allowed or "=" not in o]:
        _fail(
            f"resume={run_dir} keeps the run's own config: only {list(RESUME_OVERRIDABLE)} and, for a real robot, "
            f"its connection ({', '.join(RESUME_CONNECTION_KEYS)}) may change, not {bad}"
        )


def _check_connection_overrides(run_dir: Path, cfg: DictConfig, extra: Sequence[str]) -> None:
    """Connection keys apply to a run on a real robot only."""
    given = [o.split("=", 1)[0] for o in extra if o.split("=", 1)[0] in RESUME_CONNECTION_KEYS]
    kind = OmegaConf.select(cfg, "backend.kind", default="sim")
    if given and kind != "ros":
        _fail(f"resume={run_dir}: {given} apply to a real robot (backend.kind = ros); this run's backend is {kind}")
    if given:
        log.info("resuming with a new connection: %s", " ".join(o for o in extra if o.split("=", 1)[0] in given))


def resume_run(run_dir: Path, overrides: Sequence[str]) -> int:
    """Continue the run in ``run_dir`` with its own saved config (``.hydra/config.yaml``); returns the exit code."""
    config_file = RunDir(run_dir).config_yaml
    if not run_dir.is_dir():
        _fail(f"resume={run_dir}: {'no such run dir' if not run_dir.exists() else 'not a directory'}")
    if not config_file.is_file():
        _fail(f"resume={run_dir}: {config_file} does not exist (is it a sim2real-train run dir?)")
    extra = [o for o in overrides if not o.startswith("resume=")]
    _check_resume_overrides(run_dir, extra)
    try:
        with claim_run_dir(run_dir, resume=True):  # before anything is read or written: a second process is refused
            cfg = _load_saved_config(config_file, extra)
            _check_connection_overrides(run_dir, cfg, extra)
            _log_to_console_and_train_log(run_dir)
            return launch(cfg, run_dir, resume=True)
    except (RunDirRefused, CannotResume) as err:
        _fail(f"resume={run_dir}: {err}", "refused")
    except RunSetupError as err:
        _fail(str(err))
    except RobotUnavailable as err:
        print(f"sim2real-train: the robot is unavailable (while setting up): {err}; nothing was changed; then: "
              f"sim2real-train resume={run_dir}", file=sys.stderr)  # fmt: skip
        return STOPPED_EXIT
    except KeyboardInterrupt as err:  # a stop signal while setting up
        reason, code = stop_reason(err)
        print(f"sim2real-train: {reason} while setting up; nothing was changed: sim2real-train resume={run_dir}",
              file=sys.stderr)  # fmt: skip
        return code
    except OSError as err:  # the run dir cannot be written while setting up
        print(f"sim2real-train: cannot write {run_dir}: {err}; then: sim2real-train resume={run_dir}", file=sys.stderr)
        return STOPPED_EXIT


def _log_to_console_and_train_log(run_dir: Path) -> None:
    """What Hydra's logging does for a fresh run: the console and ``train.log`` (opened at the first record, so a
    refused resume leaves it as it was; a full disk is reported once)."""
    logging.basicConfig(
        level=logging.INFO,
        format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s",
        handlers=[logging.StreamHandler(sys.stdout), RunLogHandler(RunDir(run_dir).train_log, delay=True)],
    )


def _main(args: list[str]) -> None:
    given = [a.split("=", 1)[1] for a in args if a.startswith("resume=")]
    multirun = any(a in ("-m", "--multirun") for a in args)
    if given and given[-1] == "":
        _fail("resume= needs the run dir to continue: sim2real-train resume=<run dir>")
    if given and given[-1] != "null":
        if multirun:
            _fail("resume=<run dir> continues one run and takes no -m: sim2real-train resume=<run dir>")
        sys.exit(resume_run(Path(given[-1]), args))
    _hydra_main()


def main() -> None:
    """Console entry point: ``resume=<run dir>`` bypasses Hydra's composition, everything else goes through it."""
    # tianshou compiles its GAE / n-step kernels with numba when an algorithm is built: 3-10 s per process that
    # buys nothing for 1-step returns on small batches (bench_dqn: the same compute per episode either way).
    # NUMBA_DISABLE_JIT=0 in the environment turns the compiler back on.
    os.environ.setdefault("NUMBA_DISABLE_JIT", "1")
    register_configs()
    with program_stops("sim2real-train"):
        _main(sys.argv[1:])


if __name__ == "__main__":
    main()
