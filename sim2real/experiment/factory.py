"""The one place where config becomes objects: the world, the backend, the env and the agent of a run.

A run is built from its validated, typed sections alone (:func:`sim2real.experiment.config.validation.validate`);
nothing here reads the raw config. The arena's pieces can also be built from preset names (``case="1v2"`` reads
``conf/case/1v2.yaml``), plain mappings or typed params objects, each validated by its params dataclass (types,
unknown keys, non-finite numbers, ranges: :func:`sim2real.experiment.config.presets.build_params`) before anything
is built. Everything below this module takes typed arguments. Errors name the key (:class:`RunSetupError`).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, TypeVar, cast

import gymnasium as gym
from omegaconf import DictConfig, OmegaConf

from sim2real.agents.base import Agent, AlgorithmParams, WarmStartSettings
from sim2real.agents.registry import agent_factory, is_model_based
from sim2real.envs.arena_env import ArenaEnv
from sim2real.envs.gym_task import TaskParams, load_task_model, make_task_env, run_labels
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.config.validation import (
    BAD_VALUE,
    BackendParams,
    RunSections,
    RunSetupError,
    backend_params,
    validate,
)
from sim2real.experiment.runformat.checkpoint import CheckpointError
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runner.run import RunSpec
from sim2real.experiment.runner.seeding import seed_everything
from sim2real.experiment.runner.transfer import TransferError, find_source_run, hand_over, load_source_run
from sim2real.experiment.runner.warm_start import warm_start
from sim2real.robots.base import Backend, SimulatedField
from sim2real.robots.sim import SimBackend, SimParams
from sim2real.sensing.detection import DetectionParams
from sim2real.world.build import ArenaParams, World, make_world
from sim2real.world.case import Case

__all__ = [
    "BuiltBackend",
    "BuiltRun",
    "RunSections",
    "RunSetupError",
    "build_agent",
    "build_arena_env",
    "build_backend",
    "build_backend_params",
    "build_env",
    "build_run",
    "build_world",
    "validate",
    "write_field_record",
]

log = logging.getLogger("sim2real.train")

P = TypeVar("P")

#: a group's values as a caller may give them: a preset name, plain values (a composed DictConfig too) or params
Values = str | Mapping[str, object] | DictConfig


# --- the arena's world, backend and env ---


def _params(cls: type[P], group: str, value: Values | P) -> P:
    """The validated params of ``group`` from a preset name, plain values or a params object."""
    if isinstance(value, str):
        return build_params(cls, preset(group, value), group)
    if isinstance(value, DictConfig):
        return build_params(cls, OmegaConf.to_container(value, resolve=True), group)
    return build_params(cls, value, group)


def build_world(
    *,
    arena: Values | ArenaParams = "icra2019",
    case: Values | Case = "1v2",
    episode_length: int | None = None,
) -> World:
    """The world of an experiment (arena, case, grid), checked: the start is a free cell, enemies are on the field.

    ``episode_length`` overrides the case's iterations per episode.
    """
    arena_params = _params(ArenaParams, "arena", arena)
    case_params = _params(Case, "case", case)
    if episode_length is not None:
        case_params = build_params(Case, {**vars(case_params), "episode_length": episode_length}, "case")
    return make_world(arena_params, case_params)


@dataclass(frozen=True)
class BuiltBackend:
    """A backend and the params it was built from."""

    backend: Backend
    params: BackendParams


def build_backend_params(values: Values | BackendParams) -> BackendParams:
    """The params of the backend ``values`` describe: ``SimParams`` (``kind: sim``) or ``RosParams`` (``ros``)."""
    if isinstance(values, DictConfig):
        return backend_params(cast(dict[str, object], OmegaConf.to_container(values, resolve=True)))
    return backend_params(values)


def build_backend(values: Values | BackendParams, *, world: World, detection: DetectionParams) -> BuiltBackend:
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
    case: Values | Case = "1v2",
    arena: Values | ArenaParams = "icra2019",
    backend: Values | BackendParams = "sim",
    detection: Values | DetectionParams = "default",
    detection_slots: int = 3,
    episode_length: int | None = None,
) -> ArenaEnv:
    """The arena env from presets or values: ``gym.make("sim2real/Arena-v0", case="1v2", backend="twin")``."""
    world = build_world(arena=arena, case=case, episode_length=episode_length)
    detection_params = _params(DetectionParams, "detection", detection)
    built = build_backend(backend, world=world, detection=detection_params)
    return ArenaEnv(
        world=world,
        backend=built.backend,
        backend_params=built.params,
        detection=detection_params,
        detection_slots=detection_slots,
    )


# --- a run of sim2real-train ---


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
        return build_arena_env(
            case=config.case, arena=config.arena, backend=sections.backend, detection=config.detection
        )
    except BAD_VALUE as err:
        raise RunSetupError(str(err)) from err


def build_agent(params: AlgorithmParams, env: gym.Env, seed: int, task: TaskParams) -> Agent:
    """The algorithm's agent for ``env``; a task's model (its differentiable reward) goes to model-based agents;
    an agent whose params ask for a warm start (``algo.init_from``) gets the earlier run's record."""
    try:
        task_model = load_task_model(task) if is_model_based(params.name) else None
        agent = agent_factory(params.name)(params, env, seed, task=task_model)
    except (TypeError, ValueError) as err:
        raise RunSetupError(f"algo={params.name} on task={task.name}: {err}") from err
    if isinstance(params, WarmStartSettings) and params.init_from:
        try:
            warm_start(agent, init_from=params.init_from, init_model=params.init_model)
        except (ValueError, CheckpointError) as err:  # TableError is a ValueError
            raise RunSetupError(str(err)) from err
    return agent


class BuiltRun(NamedTuple):
    """What :func:`sim2real.experiment.runner.run.run_training` runs: ``spec, env, agent = build_run(...)``."""

    spec: RunSpec
    env: gym.Env
    agent: Agent


def build_run(cfg: DictConfig, run_dir: Path) -> BuiltRun:
    """Validate the config, seed every generator and build the run's spec, environment and agent.

    Raises:
        RunSetupError: a bad value, naming its key (nothing has been recorded yet).
    """
    sections = validate(cfg)
    env = build_env(sections)
    import torch  # a heavy import: only once the config is known to be good

    # process-wide torch state is the run's to set, never an agent's
    torch.set_num_threads(sections.config.torch_threads)
    torch.set_flush_denormal(sections.config.torch_flush_denormal)
    seed_everything(sections.seed)  # in every job: joblib's loky workers are reused across jobs
    try:  # some values only the built env can check (the spaces, the replay buffer's memory)
        agent = build_agent(sections.algo, env, sections.seed, sections.task)
        if sections.transfer.mode != "none":
            _take_over_source_agent(sections, agent, run_dir)
    except RunSetupError:
        env.close()  # a robot's connection too
        raise
    write_field_record(env, run_dir)
    spec = RunSpec(
        run_dir=run_dir,
        train_episodes=0 if sections.transfer.mode == "zero_shot" else sections.train_episodes,
        eval_episodes=sections.eval.episodes,
        seed=sections.seed,
        labels=_labels(sections),
        optimal_reward=_optimal_reward(env, sections.task),
        progress=sections.output.progress,
        log_every=sections.output.log_every,
        checkpoint_every_s=sections.output.checkpoint_every_s,
    )
    return BuiltRun(spec, env, agent)


def _labels(sections: RunSections) -> dict[str, str | int]:
    """The CSV label columns: ``algo``, ``case``, ``backend`` (a Gymnasium task: its name and ``gym``), ``seed``."""
    task = sections.task
    case, backend = run_labels(
        task=task.name, env_id=task.env_id, case=sections.config.case.name, backend=sections.backend.name
    )
    return {"algo": sections.algo.name, "case": case, "backend": backend, "seed": sections.seed}


def _optimal_reward(env: gym.Env, task: TaskParams) -> float:
    """The ``optimal_reward`` column: the arena oracle's optimum, a task's known optimum, else NaN."""
    if isinstance(env.unwrapped, ArenaEnv):
        return float(env.unwrapped.oracle.reward)
    return float("nan") if task.optimal_return is None else float(task.optimal_return)


def _take_over_source_agent(sections: RunSections, agent: Agent, run_dir: Path) -> None:
    """Load the final agent of ``transfer.source`` into ``agent`` (fine-tune or zero-shot)."""
    transfer, algo, case = sections.transfer, sections.algo.name, sections.config.case.name
    try:
        where = find_source_run(transfer.source or "", algo=algo, case=case, seed=sections.seed, exclude=run_dir)
        source = load_source_run(where)
        hand_over(agent, source, algo=algo)
    except TransferError as err:
        raise RunSetupError(str(err)) from err
    record = {"mode": transfer.mode, "source_run": str(where.resolve()), "source_backend": source.name("backend")}
    RunDir(run_dir).transfer_record.write_text(json.dumps(record, indent=1) + "\n")
    if source.name("case") != case:
        log.warning("transfer: the source agent was trained on case %s, this run is case %s", source.name("case"), case)
    log.info("transfer (%s): the final agent of %s (backend %s)", transfer.mode, where, source.name("backend"))


def write_field_record(env: gym.Env, run_dir: Path) -> None:
    """``<run dir>/field.json`` for a simulated backend: its gap, the drawn field, the noise-free optimum
    (``optimal_reward``, as in episodes.csv), the nominal arena's, and the best *expected* episodic reward under
    the backend's noise (``expected_optimum``; what the transfer figure measures reaching), and the noise-free
    optimum by ground truth (``true_optimum``: the truly visible count, not the detector's). Real robots: none."""
    arena_env = env.unwrapped
    if not isinstance(arena_env, ArenaEnv) or not isinstance(arena_env.backend, SimulatedField):
        return
    field = arena_env.backend.field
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
