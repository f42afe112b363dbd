"""``sim2real-train``: compose the config with Hydra, build env and agent, run, write CSVs and checkpoints.

Usage::

    sim2real-train                                   # the defaults (conf/config.yaml)
    sim2real-train algo=dqn case=1v1 backend=twin seed=3 train.episodes=100
    sim2real-train -m algo=dqn algo.lr=0.001,0.01,0.1 'seed=range(7)'
    sim2real-train -m hydra/launcher=joblib algo.lr=0.001,0.01 'seed=range(4)'
    sim2real-train resume=outputs/runs/2026-12-13/10-00-00_dqn_1v2_sim_s0

This module is the only place that turns config into objects; everything below takes typed arguments.
"""

from __future__ import annotations

import logging
import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import gymnasium as gym
import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sim2real.backends.base import RobotUnavailable
from sim2real.config.presets import ConfigError, build_params
from sim2real.config.schema import EvalSection, OutputSection, TrainConfig, TrainSection, register_configs
from sim2real.envs.gym_task import TaskParams, load_model_task, make_task_env, run_labels
from sim2real.world.arena import ArenaError

log = logging.getLogger("sim2real.train")

#: keys that ``resume=<run dir>`` may override (they change what is printed, not what is computed)
RESUME_OVERRIDABLE = ("output.", "torch_threads")
CONFIG_ERROR_EXIT = 2
ROBOT_UNAVAILABLE_EXIT = 3  # the runner's RunStopped uses the same code when the robot goes away mid-run


class RunSetupError(ValueError):
    """A configuration that cannot run: the message names the key."""


def _container(node: Any) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)


def validate(cfg: DictConfig) -> dict[str, Any]:
    """Build every parameter object once (types, unknown keys, ranges) and return the plain sections.

    Raises:
        RunSetupError: naming the offending key.
    """
    from sim2real.agents.registry import params_class

    try:
        sections = {
            "train": build_params(TrainSection, _container(cfg.train), "train"),
            "eval": build_params(EvalSection, _container(cfg.eval), "eval"),
            "output": build_params(OutputSection, _container(cfg.output), "output"),
            "task": build_params(TaskParams, _container(cfg.task), "task"),
        }
        if int(cfg.torch_threads) < 1:
            raise ConfigError(f"torch_threads = {cfg.torch_threads} must be at least 1")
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

    from sim2real.runner.checkpoint import seed_everything
    from sim2real.runner.run import RunSpec

    torch.set_num_threads(int(cfg.torch_threads))
    seed = int(cfg.seed)
    seed_everything(seed)  # in every job: joblib's loky workers are reused across jobs
    agent = _build_agent(sections["algo"], env, seed, task)
    case, backend = run_labels(task=task.name, env_id=task.env_id, case=cfg.case.name, backend=cfg.backend.name)
    spec = RunSpec(
        run_dir=run_dir,
        train_episodes=sections["train"].episodes,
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


def run(cfg: DictConfig, run_dir: Path, resume: bool) -> int:
    """Validate, build, train and test; returns the process exit code."""
    from sim2real.runner.run import RunStopped, run_training

    spec, env, agent = build_run(cfg, run_dir)
    log.info("%s run in %s", "continuing the" if resume else "starting a", run_dir)
    try:
        run_training(spec, env, agent, resume=resume)
    except RunStopped as err:
        log.error("%s", err)
        return err.exit_code
    finally:
        env.close()
    log.info("finished: %s", _summary(run_dir / "episodes.csv"))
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
    """Remove a run dir that holds nothing but Hydra's own files (a run stopped by a config error)."""
    leftovers = [p for p in run_dir.iterdir() if p.name != ".hydra" and p.suffix != ".log"]
    if not leftovers:
        shutil.rmtree(run_dir, ignore_errors=True)


def _robot_unavailable(err: RobotUnavailable, run_dir: Path | None) -> int:
    then = f"; then: sim2real-train resume={run_dir}" if run_dir else "; nothing was written"
    print(f"sim2real-train: the robot is unavailable (while setting up): {err}{then}", file=sys.stderr)
    return ROBOT_UNAVAILABLE_EXIT


def _fail(message: str) -> NoReturn:
    print(f"sim2real-train: configuration error: {message}", file=sys.stderr)
    sys.exit(CONFIG_ERROR_EXIT)


@hydra.main(version_base="1.3", config_path="pkg://sim2real.conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if cfg.resume is not None:
        _discard_run_dir(run_dir)
        _fail("resume=<run dir> takes no other overrides and no -m; run: sim2real-train resume=<run dir>")
    try:
        code = run(cfg, run_dir, resume=False)
    except RunSetupError as err:
        _discard_run_dir(run_dir)
        _fail(str(err))
    except RobotUnavailable as err:  # while connecting, before the first episode
        _discard_run_dir(run_dir)
        code = _robot_unavailable(err, None)
    if code:
        sys.exit(code)


def _resume_target(args: Sequence[str]) -> str | None:
    values = [a.split("=", 1)[1] for a in args if a.startswith("resume=")]
    return values[-1] if values and values[-1] not in ("", "null") else None


def resume_run(run_dir: Path, overrides: Sequence[str]) -> int:
    """Continue the run in ``run_dir`` with its own saved config (``.hydra/config.yaml``)."""
    config_file = run_dir / ".hydra" / "config.yaml"
    if not config_file.is_file():
        _fail(f"resume={run_dir}: {config_file} does not exist (is it a sim2real-train run dir?)")
    extra = [o for o in overrides if not o.startswith("resume=")]
    if bad := [o for o in extra if not o.startswith(RESUME_OVERRIDABLE)]:
        _fail(f"resume={run_dir} keeps the run's own config; only {list(RESUME_OVERRIDABLE)} may change, not {bad}")
    try:  # the schema supplies keys that an older run's config lacks
        saved = OmegaConf.merge(OmegaConf.structured(TrainConfig), OmegaConf.load(config_file))
        cfg = OmegaConf.merge(saved, OmegaConf.from_dotlist(extra))
    except OmegaConfBaseException as err:
        _fail(f"resume={run_dir}: {config_file}: {str(err).splitlines()[0]}")
    logging.basicConfig(
        level=logging.INFO,
        format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s",
        handlers=[logging.StreamHandler(sys.stdout), logging.FileHandler(run_dir / "train.log")],
    )
    try:
        return run(cfg, run_dir, resume=True)
    except RunSetupError as err:
        _fail(str(err))
    except RobotUnavailable as err:
        return _robot_unavailable(err, run_dir)
    return CONFIG_ERROR_EXIT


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
