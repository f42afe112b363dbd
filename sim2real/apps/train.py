"""``sim2real-train``: compose the config with Hydra, build env and agent, run, write CSVs and checkpoints.

Usage::

    sim2real-train                                   # the defaults (conf/config.yaml)
    sim2real-train algo=dqn case=1v1 backend=twin seed=3 train.episodes=100
    sim2real-train -m algo=dqn algo.lr=0.001,0.01,0.1 'seed=range(7)'
    sim2real-train -m hydra/launcher=joblib algo.lr=0.001,0.01 'seed=range(4)'
    sim2real-train resume=outputs/runs/2026-12-13/10-00-00_dqn_1v2_sim_s0
    sim2real-train algo=dqn backend=twin gap=mild transfer.mode=finetune transfer.source=<sim run dir>

This module is the only place that turns config into objects; everything below takes typed arguments.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import gymnasium as gym
import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from sim2real.apps.guard import record_refused_job
from sim2real.core.errors import ConfigError
from sim2real.envs.gym_task import TaskParams, load_model_task, make_task_env, run_labels
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.config.schema import (
    EvalSection,
    OutputSection,
    TrainConfig,
    TrainSection,
    TransferSection,
    register_configs,
)
from sim2real.experiment.runformat.layout import FIELD_RECORD, SETUP_FILES, TRANSFER_RECORD, RunDir
from sim2real.experiment.runner.rundir import RunDirInUse, hold_run_dir, recorded_run
from sim2real.robots.base import RobotUnavailable
from sim2real.world.arena import ArenaError

log = logging.getLogger("sim2real.train")

#: keys that ``resume=<run dir>`` may override (they change what is printed, not what is computed)
RESUME_OVERRIDABLE = ("output.", "torch_threads")
CONFIG_ERROR_EXIT = 2
ROBOT_UNAVAILABLE_EXIT = 3  # the runner's RunStopped uses the same code when the robot goes away mid-run
#: seeds go to numpy's legacy generator and tianshou's replay buffer, which take 32-bit seeds
MAX_SEED = 2**32 - 1


class RunSetupError(ValueError):
    """A configuration that cannot run: the message names the key."""


def _container(node: Any) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)


def _mandatory_keys(values: Any, prefix: str) -> list[str]:
    """Dotted keys that a preset marks ``???`` (must be given)."""
    if isinstance(values, dict):
        return [k for name, value in values.items() for k in _mandatory_keys(value, f"{prefix}.{name}")]
    return [prefix] if values == "???" else []


def _check_mandatory(cfg: DictConfig) -> None:
    """Refuse a selected option whose ``???`` keys were not given: Hydra's merge into the typed schema replaces
    an unset ``???`` by the schema's default (``arena=rosmap`` without ``arena.map_yaml`` would run on an empty
    field)."""
    if not HydraConfig.initialized():
        return
    for group, option in HydraConfig.get().runtime.choices.items():
        if "/" in group or "@" in group or group.startswith("hydra") or option is None:
            continue
        try:
            raw = preset(group, str(option))
        except ConfigError:  # an option from --config-dir: its schema checks it when the run starts
            continue
        for key in _mandatory_keys(raw, group):
            if OmegaConf.select(cfg, key, default=None, throw_on_missing=False) in (None, "???"):
                raise ConfigError(f"{key} must be given: {group}={option} needs {key}=<value> on the command line")


def validate(cfg: DictConfig) -> dict[str, Any]:
    """Build every parameter object once (types, unknown keys, ranges) and return the plain sections.

    Raises:
        RunSetupError: naming the offending key.
    """
    from sim2real.agents.registry import params_class

    try:
        _check_mandatory(cfg)
        sections = {
            "train": build_params(TrainSection, _container(cfg.train), "train"),
            "eval": build_params(EvalSection, _container(cfg.eval), "eval"),
            "output": build_params(OutputSection, _container(cfg.output), "output"),
            "task": build_params(TaskParams, _container(cfg.task), "task"),
            "transfer": build_params(TransferSection, _container(cfg.get("transfer", {})), "transfer"),
        }
        if sections["transfer"].mode == "zero_shot" and sections["eval"].episodes < 1:
            raise ConfigError("transfer.mode = zero_shot only tests the source's agent: eval.episodes must be >= 1")
        if int(cfg.torch_threads) < 1:
            raise ConfigError(f"torch_threads = {cfg.torch_threads} must be at least 1")
        if not 0 <= int(cfg.seed) <= MAX_SEED:
            raise ConfigError(f"seed = {cfg.seed} must lie in 0..{MAX_SEED} (numpy and tianshou take 32-bit seeds)")
        algo = _container(cfg.algo)
        sections["algo"] = build_params(params_class(str(algo.get("name"))), algo, "algo")
    except KeyError as err:
        raise RunSetupError(str(err.args[0])) from err
    except (ConfigError, ArenaError, OmegaConfBaseException, ValueError) as err:
        raise RunSetupError(str(err)) from err
    return sections


def build_env(cfg: DictConfig, task: TaskParams | None = None):
    """The env of the config: a Gymnasium task's env, else the ArenaEnv (validates arena, case, backend and
    detection)."""
    from sim2real.envs.arena_env import ArenaEnv

    task = task or build_params(TaskParams, _container(cfg.task), "task")
    if not task.is_arena:
        try:
            return make_task_env(task)
        except (TypeError, ValueError, gym.error.Error) as err:  # bad env_kwargs, a space it cannot discretise
            raise RunSetupError(f"task={task.name}: {err}") from err
    try:
        return ArenaEnv(
            case=_container(cfg.case),
            arena=_container(cfg.arena),
            backend=_container(cfg.backend),
            detection=_container(cfg.detection),
        )
    except (ConfigError, ArenaError, OmegaConfBaseException, ValueError) as err:
        raise RunSetupError(str(err)) from err


def build_run(cfg: DictConfig, run_dir: Path):
    """Validate the config, seed every generator and build the run's spec, environment and agent.

    Raises:
        RunSetupError: a bad value, naming its key (nothing has been written yet).
    """
    sections = validate(cfg)
    task = sections["task"]
    env = build_env(cfg, task)
    import torch  # heavy imports only once the config is known to be good

    from sim2real.experiment.runner.run import RunSpec
    from sim2real.experiment.runner.seeding import seed_everything

    torch.set_num_threads(int(cfg.torch_threads))
    seed = int(cfg.seed)
    seed_everything(seed)  # in every job: joblib's loky workers are reused across jobs
    transfer = sections["transfer"]
    try:  # some values only the built env can check (the spaces, the replay buffer's memory)
        agent = _build_agent(sections["algo"], env, seed, task)
        if transfer.mode != "none":
            _take_over_source_agent(transfer, cfg, agent, run_dir)
    except RunSetupError:
        env.close()  # a robot's connection too
        raise
    write_field_record(env, run_dir)
    case, backend = run_labels(task=task.name, env_id=task.env_id, case=cfg.case.name, backend=cfg.backend.name)
    spec = RunSpec(
        run_dir=run_dir,
        train_episodes=0 if transfer.mode == "zero_shot" else sections["train"].episodes,
        eval_episodes=sections["eval"].episodes,
        seed=seed,
        labels={"algo": cfg.algo.name, "case": case, "backend": backend, "seed": seed},
        optimal_reward=float(env.oracle.reward) if task.is_arena else _optional(task.optimal_return),
        progress=sections["output"].progress,
        log_every=sections["output"].log_every,
    )
    return spec, env, agent


def _build_agent(params: Any, env: Any, seed: int, task: TaskParams) -> Any:
    """The algorithm's agent for ``env``; a task's model (its differentiable reward) goes to model-based agents."""
    from sim2real.agents.registry import agent_factory, is_model_based

    try:
        model_task = load_model_task(task) if is_model_based(params.name) else None
        return agent_factory(params.name)(params, env, seed, task=model_task)
    except (TypeError, ValueError) as err:
        raise RunSetupError(f"algo={params.name} on task={task.name}: {err}") from err


def _optional(value: float | None) -> float:
    return float("nan") if value is None else float(value)


def _take_over_source_agent(transfer: TransferSection, cfg: DictConfig, agent: Any, run_dir: Path) -> None:
    """Load the final agent of ``transfer.source`` into ``agent`` (fine-tune or zero-shot)."""
    from sim2real.experiment.runner.transfer import TransferError, find_source_run, hand_over, load_source_run

    names = {"algo": str(cfg.algo.name), "case": str(cfg.case.name), "seed": int(cfg.seed)}
    try:
        where = find_source_run(transfer.source or "", **names, exclude=run_dir)
        source = load_source_run(where)
        hand_over(agent, source, algo=str(cfg.algo.name))
    except TransferError as err:
        raise RunSetupError(str(err)) from err
    record = {"mode": transfer.mode, "source_run": str(where.resolve()), "source_backend": source.name("backend")}
    (run_dir / TRANSFER_RECORD).write_text(json.dumps(record, indent=1) + "\n")
    if source.name("case") != cfg.case.name:
        log.warning("transfer: the source agent was trained on case %s, this run is case %s", source.name("case"),
                    cfg.case.name)  # fmt: skip
    log.info("transfer (%s): the final agent of %s (backend %s)", transfer.mode, where, source.name("backend"))


def write_field_record(env: Any, run_dir: Path) -> None:
    """``<run dir>/field.json`` for a simulated backend: its gap, the drawn field, the noise-free optimum
    (``optimal_reward``, as in episodes.csv), the nominal arena's, and the best *expected* episodic reward under
    the backend's noise (``expected_optimum``; what the transfer figure measures reaching). Real robots: none."""
    field = getattr(getattr(env, "backend", None), "field", None)
    if field is None:
        return
    expected = env.expected_optimum()
    record = {
        "backend": env.backend_params.name,
        "gap": field.params.name,
        "gap_active": field.params.active,
        "optimal_reward": env.oracle.reward,
        "nominal_optimal_reward": env.nominal_oracle.reward,
        "expected_optimum": round(expected.reward, 4),
        "expected_optimum_path": [list(cell) for cell in expected.path],
        "field": field.record(),
    }
    text = json.dumps(record, indent=1)
    text = re.sub(r"\[\s+([-\d.e,\s]+?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    (run_dir / FIELD_RECORD).write_text(text + "\n")  # number lists on one line each


def run(cfg: DictConfig, run_dir: Path, resume: bool) -> int:
    """Validate, build, train and test, holding the run dir's lock throughout; returns the process exit code.

    Raises:
        RunDirInUse, RunExists, CannotResume: refused before anything was changed.
        RunSetupError, RobotUnavailable: while setting up (nothing recorded yet).
    """
    from sim2real.experiment.runner.run import RunExists, RunStopped, run_training

    with hold_run_dir(run_dir):
        if not resume and (held := recorded_run(run_dir)):  # before connecting to any robot
            raise RunExists(f"{run_dir} already holds a run ({held}); continue it with resume={run_dir}")
        spec, env, agent = build_run(cfg, run_dir)
        if not resume:  # a resumed run says so once its checks have passed (sim2real.experiment.runner.run)
            log.info("starting a run in %s", run_dir)
        try:
            run_training(spec, env, agent, resume=resume)
        except RunStopped as err:
            if resume or err.episodes_kept:
                log.error("%s", err)
                return err.exit_code
            _discard_run_dir(run_dir)
            print(
                f"sim2real-train: {err.reason}; no episode had finished, so nothing was recorded (the run dir is "
                "removed): start the run again",
                file=sys.stderr,
            )
            return err.exit_code
        finally:
            env.close()
    log.info("finished: %s", _summary(RunDir(run_dir).episodes_csv))
    return 0


def _summary(episodes_csv: Path) -> str:
    """Mean reward per phase of a finished run, one line."""
    import pandas as pd

    table = pd.read_csv(episodes_csv)
    means = table.groupby("phase")["reward"].mean()
    optimum = table["optimal_reward"].iloc[0] if len(table) else float("nan")
    parts = [f"mean {phase} reward {means[phase]:.2f}" for phase in ("train", "test") if phase in means]
    known = f" (optimum {optimum:g})" if pd.notna(optimum) else ""
    return ", ".join(parts) + f"{known}; episodes in {episodes_csv}"


def _discard_run_dir(run_dir: Path) -> None:
    """Remove what a fresh run wrote before it recorded anything (a config error, a robot unavailable before the
    first episode finished). Only the files such a run writes are removed, and only while it recorded nothing."""
    if recorded_run(run_dir):
        return
    for name in SETUP_FILES:
        (run_dir / name).unlink(missing_ok=True)
    for folder in (RunDir(run_dir).config_yaml.parent, run_dir):
        with contextlib.suppress(OSError):  # something else is in it: leave it
            folder.rmdir()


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
        code = run(cfg, run_dir, resume=False)
    except (RunDirInUse, RunExists, CannotResume) as err:  # another run's dir: touch nothing
        if multirun:
            return _refuse_job(str(err), run_dir)
        _fail(str(err), "refused")
    except RunSetupError as err:
        _discard_run_dir(run_dir)
        if multirun:
            return _refuse_job(str(err), run_dir)
        _fail(str(err))
    except RobotUnavailable as err:  # while connecting, before the first episode
        _discard_run_dir(run_dir)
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
        loaded = OmegaConf.load(config_file)
        if not isinstance(loaded, DictConfig):
            raise ValueError(f"it holds a {type(loaded).__name__}, not a mapping of config sections")
        saved = OmegaConf.merge(OmegaConf.structured(TrainConfig), loaded)
        return OmegaConf.merge(saved, OmegaConf.from_dotlist(extra))  # type: ignore[return-value]
    except (OmegaConfBaseException, yaml.YAMLError, UnicodeDecodeError, ValueError, TypeError) as err:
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
            return run(cfg, run_dir, resume=True)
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
