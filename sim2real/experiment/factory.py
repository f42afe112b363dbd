"""The one place where config becomes objects: the world, the backend, the env and the agent of a run.

Values come as preset names (``case="1v2"`` reads ``conf/case/1v2.yaml``), plain mappings, typed params objects
or a composed Hydra config; every value is validated by its params dataclass (types, unknown keys, non-finite
numbers, ranges: :func:`sim2real.experiment.config.presets.build_params`) before anything is built. Everything
below this module takes typed arguments. Errors name the key (:class:`RunSetupError`).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sim2real.agents.base import Agent
from sim2real.core.errors import ConfigError
from sim2real.envs.arena_env import ArenaEnv
from sim2real.envs.gym_task import TaskParams, load_model_task, make_task_env, run_labels
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.config.schema import EvalSection, OutputSection, TrainConfig, TrainSection, TransferSection
from sim2real.experiment.runformat.layout import RunDir
from sim2real.robots.base import Backend
from sim2real.robots.sim import SimBackend, SimParams
from sim2real.sensing.detection import DetectionParams
from sim2real.world.arena import ArenaError
from sim2real.world.build import ArenaParams, World, make_world
from sim2real.world.case import Case

log = logging.getLogger("sim2real.train")

#: the errors a bad config value raises while it is being turned into objects
_BAD_VALUE = (ConfigError, ArenaError, OmegaConfBaseException, ValueError)


class RunSetupError(ValueError):
    """A configuration that cannot run: the message names the key."""


# --- the arena's world, backend and env ---


def _values(group: str, value: Any) -> Any:
    """A preset name's contents, a DictConfig as plain values, anything else as it is."""
    if isinstance(value, str):
        return preset(group, value)
    if isinstance(value, DictConfig):
        return OmegaConf.to_container(value, resolve=True)
    return value


def build_world(
    *,
    arena: str | Mapping[str, Any] | ArenaParams = "icra2019",
    case: str | Mapping[str, Any] | Case = "1v2",
    episode_length: int | None = None,
) -> World:
    """The world of an experiment (arena, case, grid), checked: the start is a free cell, enemies are on the field.

    ``episode_length`` overrides the case's iterations per episode.
    """
    arena_params = build_params(ArenaParams, _values("arena", arena), "arena")
    case_params = build_params(Case, _values("case", case), "case")
    if episode_length is not None:
        case_params = build_params(Case, {**vars(case_params), "episode_length": episode_length}, "case")
    return make_world(arena_params, case_params)


@dataclass(frozen=True)
class BuiltBackend:
    """A backend and the params it was built from (``SimParams`` or ``RosParams``)."""

    backend: Backend
    params: Any


def build_backend_params(values: str | Mapping[str, Any] | Any) -> Any:
    """The params of the backend ``values`` describe: ``SimParams`` (``kind: sim``) or ``RosParams`` (``ros``)."""
    values = _values("backend", values)
    kind = values.get("kind", "sim") if isinstance(values, Mapping) else getattr(values, "kind", "sim")
    if kind == "sim":
        return build_params(SimParams, values, "backend")
    if kind == "ros":
        from sim2real.robots.ros.params import RosParams  # no ROS libraries needed for the params

        return build_params(RosParams, values, "backend")
    raise ConfigError(f"backend.kind = {kind!r} is unknown; use 'sim' or 'ros'")


def build_backend(
    values: str | Mapping[str, Any] | Any,
    *,
    world: World,
    detection: DetectionParams,
) -> BuiltBackend:
    """The backend named by ``values["kind"]``: the simulator (``sim``) or a robot through rosbridge (``ros``)."""
    params = build_backend_params(values)
    if isinstance(params, SimParams):
        backend = SimBackend(
            arena=world.arena,
            grid=world.grid,
            enemy_boxes=world.case.enemy_boxes(world.enemy_size),
            params=params,
            min_points=detection.min_points,
            start_xy=(float(world.case.start[0]), float(world.case.start[1])),
        )
        return BuiltBackend(backend, params)
    from sim2real.robots.ros.backend import RosBackend  # needs roslibpy; imported only when used

    return BuiltBackend(RosBackend(params, world), params)


def build_arena_env(
    *,
    case: str | Mapping[str, Any] | Case = "1v2",
    arena: str | Mapping[str, Any] | ArenaParams = "icra2019",
    backend: str | Mapping[str, Any] = "sim",
    detection: str | Mapping[str, Any] | DetectionParams = "default",
    detection_slots: int = 3,
    episode_length: int | None = None,
) -> ArenaEnv:
    """The arena env from presets or values: ``gym.make("sim2real/Arena-v0", case="1v2", backend="twin")``."""
    world = build_world(arena=arena, case=case, episode_length=episode_length)
    detection_params = build_params(DetectionParams, _values("detection", detection), "detection")
    built = build_backend(backend, world=world, detection=detection_params)
    return ArenaEnv(
        world=world,
        backend=built.backend,
        backend_params=built.params,
        detection=detection_params,
        detection_slots=detection_slots,
    )


# --- a run of sim2real-train ---


@dataclass(frozen=True)
class RunSections:
    """A run's config, validated and typed: ``config`` (every typed section of :class:`TrainConfig`: train, eval,
    output, task, transfer, arena, case, detection; ``backend`` and ``algo`` as plain values) and ``algo``, the
    algorithm's params dataclass (:mod:`sim2real.agents.registry`)."""

    config: TrainConfig
    algo: Any

    @property
    def train(self) -> TrainSection:
        return self.config.train

    @property
    def train_episodes(self) -> int:
        """``train.episodes``, or where it is null the algorithm's own default (``algo.train_episodes``)."""
        episodes = self.config.train.episodes
        return int(self.algo.train_episodes) if episodes is None else episodes

    @property
    def eval(self) -> EvalSection:
        return self.config.eval

    @property
    def output(self) -> OutputSection:
        return self.config.output

    @property
    def task(self) -> TaskParams:
        return self.config.task

    @property
    def transfer(self) -> TransferSection:
        return self.config.transfer


def _container(node: Any) -> dict[str, Any]:
    """A config section as a plain dict (resolved)."""
    plain = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    return dict(plain)  # type: ignore[arg-type]  # a config section is a mapping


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


def validate(cfg: DictConfig) -> RunSections:
    """Build every parameter object once (types, unknown keys, non-finite numbers, ranges, the run's own checks
    in :class:`TrainConfig`) and return the typed sections.

    Raises:
        RunSetupError: naming the offending key.
    """
    from sim2real.agents.registry import params_class

    try:
        _check_mandatory(cfg)
        values = {k: v for k, v in _container(cfg).items() if k != "hydra"}
        config = build_params(TrainConfig, values, "")
        if config.transfer.mode == "zero_shot" and config.eval.episodes < 1:
            raise ConfigError("transfer.mode = zero_shot only tests the source's agent: eval.episodes must be >= 1")
        algo = dict(config.algo)
        return RunSections(config=config, algo=build_params(params_class(str(algo.get("name"))), algo, "algo"))
    except KeyError as err:
        raise RunSetupError(str(err.args[0])) from err
    except _BAD_VALUE as err:
        raise RunSetupError(str(err)) from err


def build_env(run: DictConfig | RunSections) -> gym.Env:
    """The env of a run: a Gymnasium task's env, else the arena's (arena, case, backend, detection)."""
    sections = run if isinstance(run, RunSections) else validate(run)
    config = sections.config
    if not config.task.is_arena:
        try:
            return make_task_env(config.task)
        except (TypeError, ValueError, gym.error.Error) as err:  # bad env_kwargs, a space it cannot discretise
            raise RunSetupError(f"task={config.task.name}: {err}") from err
    try:
        return build_arena_env(case=config.case, arena=config.arena, backend=config.backend, detection=config.detection)
    except _BAD_VALUE as err:
        raise RunSetupError(str(err)) from err


def build_agent(params: Any, env: gym.Env, seed: int, task: TaskParams) -> Agent:
    """The algorithm's agent for ``env``; a task's model (its differentiable reward) goes to model-based agents."""
    from sim2real.agents.registry import agent_factory, is_model_based

    try:
        model_task = load_model_task(task) if is_model_based(params.name) else None
        agent = agent_factory(params.name)(params, env, seed, task=model_task)
    except (TypeError, ValueError) as err:
        raise RunSetupError(f"algo={params.name} on task={task.name}: {err}") from err
    if getattr(params, "init_from", None):
        from sim2real.experiment.runformat.checkpoint import CheckpointError
        from sim2real.experiment.runner.warm_start import warm_start

        try:
            warm_start(agent, init_from=params.init_from, init_model=params.init_model)
        except (ValueError, CheckpointError) as err:  # TableError is a ValueError
            raise RunSetupError(str(err)) from err
    return agent


class BuiltRun(NamedTuple):
    """What :func:`sim2real.experiment.runner.run.run_training` runs: ``spec, env, agent = build_run(...)``."""

    spec: Any  #: :class:`sim2real.experiment.runner.run.RunSpec`
    env: gym.Env
    agent: Agent


def build_run(cfg: DictConfig, run_dir: Path) -> BuiltRun:
    """Validate the config, seed every generator and build the run's spec, environment and agent.

    Raises:
        RunSetupError: a bad value, naming its key (nothing has been recorded yet).
    """
    sections = validate(cfg)
    task = sections.task
    env = build_env(sections)
    import torch  # heavy imports only once the config is known to be good

    from sim2real.experiment.runner.run import RunSpec
    from sim2real.experiment.runner.seeding import seed_everything

    # process-wide torch state is the run's to set, never an agent's
    torch.set_num_threads(int(cfg.torch_threads))
    torch.set_flush_denormal(bool(cfg.torch_flush_denormal))
    seed = int(cfg.seed)
    seed_everything(seed)  # in every job: joblib's loky workers are reused across jobs
    transfer = sections.transfer
    try:  # some values only the built env can check (the spaces, the replay buffer's memory)
        agent = build_agent(sections.algo, env, seed, task)
        if transfer.mode != "none":
            _take_over_source_agent(transfer, cfg, agent, run_dir)
    except RunSetupError:
        env.close()  # a robot's connection too
        raise
    write_field_record(env, run_dir)
    case, backend = run_labels(task=task.name, env_id=task.env_id, case=cfg.case.name, backend=cfg.backend.name)
    spec = RunSpec(
        run_dir=run_dir,
        train_episodes=0 if transfer.mode == "zero_shot" else sections.train_episodes,
        eval_episodes=sections.eval.episodes,
        seed=seed,
        labels={"algo": cfg.algo.name, "case": case, "backend": backend, "seed": seed},
        optimal_reward=_optimal_reward(env, task),
        progress=sections.output.progress,
        log_every=sections.output.log_every,
    )
    return BuiltRun(spec, env, agent)


def _optimal_reward(env: gym.Env, task: TaskParams) -> float:
    """The ``optimal_reward`` column: the arena oracle's optimum, a task's known optimum, else NaN."""
    if task.is_arena:
        return float(env.unwrapped.oracle.reward)  # type: ignore[attr-defined]
    return float("nan") if task.optimal_return is None else float(task.optimal_return)


def _take_over_source_agent(transfer: TransferSection, cfg: DictConfig, agent: Agent, run_dir: Path) -> None:
    """Load the final agent of ``transfer.source`` into ``agent`` (fine-tune or zero-shot)."""
    from sim2real.experiment.runner.transfer import TransferError, find_source_run, hand_over, load_source_run

    try:
        where = find_source_run(
            transfer.source or "", algo=str(cfg.algo.name), case=str(cfg.case.name), seed=int(cfg.seed), exclude=run_dir
        )
        source = load_source_run(where)
        hand_over(agent, source, algo=str(cfg.algo.name))
    except TransferError as err:
        raise RunSetupError(str(err)) from err
    record = {"mode": transfer.mode, "source_run": str(where.resolve()), "source_backend": source.name("backend")}
    RunDir(run_dir).transfer_record.write_text(json.dumps(record, indent=1) + "\n")
    if source.name("case") != cfg.case.name:
        log.warning("transfer: the source agent was trained on case %s, this run is case %s", source.name("case"),
                    cfg.case.name)  # fmt: skip
    log.info("transfer (%s): the final agent of %s (backend %s)", transfer.mode, where, source.name("backend"))


def write_field_record(env: gym.Env, run_dir: Path) -> None:
    """``<run dir>/field.json`` for a simulated backend: its gap, the drawn field, the noise-free optimum
    (``optimal_reward``, as in episodes.csv), the nominal arena's, and the best *expected* episodic reward under
    the backend's noise (``expected_optimum``; what the transfer figure measures reaching), and the noise-free
    optimum by ground truth (``true_optimum``: the truly visible count, not the detector's). Real robots: none."""
    arena_env = env.unwrapped
    field = getattr(getattr(arena_env, "backend", None), "field", None)
    if field is None or not isinstance(arena_env, ArenaEnv):
        return
    expected = arena_env.expected_optimum()
    record = {
        "backend": arena_env.backend_params.name,
        "gap": field.params.name,
        "gap_active": field.params.active,
        "optimal_reward": arena_env.oracle.reward,
        "nominal_optimal_reward": arena_env.nominal_oracle.reward,
        "expected_optimum": round(expected.reward, 4),
        "expected_optimum_path": [list(cell) for cell in expected.path],
        "true_optimum": arena_env.true_optimum().reward,
        "field": field.record(),
    }
    text = json.dumps(record, indent=1)
    text = re.sub(r"\[\s+([-\d.e,\s]+?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    RunDir(run_dir).field_record.write_text(text + "\n")  # number lists on one line each
