"""Hydra structured configs of ``sim2real-train``: the same dataclasses the code builds, registered as schemas.

Composition validates every group against its dataclass (types, unknown keys), before a run starts:

- ``arena``, ``case``, ``detection``: typed fields of the primary schema :class:`TrainConfig`.
- ``algo`` and ``backend``: the primary defaults list merges ``algo_schema/<choice>`` and
  ``backend_schema/<choice>`` under the chosen option (``optional algo_schema@algo: ${algo}``). Those schema
  options are registered for every packaged option: the algo's parameter dataclass (by the option's ``name``,
  :mod:`sim2real.agents.registry`), ``SimParams`` for ``kind: sim`` backends and ``RosParams`` for ``kind: ros``.
  Options added with ``--config-dir`` are validated when the run starts, before anything is written.

Range checks (negative lr, epsilon outside [0, 1], zero episodes) live in each dataclass's ``__post_init__``; the
CLI runs them by building every parameter object before anything is written.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from importlib.resources import files
from typing import Any

import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from sim2real.agents.registry import params_class
from sim2real.envs.gym_task import TaskParams, run_labels
from sim2real.robots.sim import SimParams
from sim2real.sensing.detection import DetectionParams
from sim2real.world.build import ArenaParams
from sim2real.world.case import Case


@dataclass
class TrainSection:
    """``train.*``: the training phase."""

    episodes: int = 400  #: training episodes; the config defaults it to ``algo.train_episodes``

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"train.episodes = {self.episodes} must be at least 1")


@dataclass
class EvalSection:
    """``eval.*``: the test phase after training."""

    episodes: int = 10  #: one-episode tests of the final greedy policy (the paper ran ten); 0 skips the phase

    def __post_init__(self) -> None:
        if self.episodes < 0:
            raise ValueError(f"eval.episodes = {self.episodes} must not be negative")


@dataclass
class OutputSection:
    """``output.*``: what the run prints (files are always written)."""

    progress: bool = True  #: a tqdm bar over episodes when stderr is a terminal, plain lines otherwise
    log_every: int = 10  #: plain progress lines every N episodes when no bar is shown (0: none)

    def __post_init__(self) -> None:
        if self.log_every < 0:
            raise ValueError(f"output.log_every = {self.log_every} must not be negative")


#: ``transfer.mode``: learn from scratch, continue a trained run's agent, or only test it.
TRANSFER_MODES = ("none", "finetune", "zero_shot")


@dataclass
class TransferSection:
    """``transfer.*``: start from the final agent of another run (policy transfer, e.g. simulator to twin).

    ``mode``: ``none`` (learn from scratch), ``finetune`` (load the source run's final agent, then train
    ``train.episodes`` episodes and test), ``zero_shot`` (load it and run only the ``eval.episodes`` test episodes:
    nothing is learnt). ``source``: the trained run's directory, or a folder holding runs (the one with this
    run's ``algo.name``, ``case.name`` and ``seed`` is taken, so a multirun can pair every job with its source).
    """

    mode: str = "none"
    source: str | None = None

    def __post_init__(self) -> None:
        if self.mode not in TRANSFER_MODES:
            raise ValueError(f"transfer.mode = {self.mode!r} must be one of {list(TRANSFER_MODES)}")
        if self.mode != "none" and not self.source:
            raise ValueError(f"transfer.mode = {self.mode} needs transfer.source=<run dir or folder of runs>")
        if self.mode == "none" and self.source:
            raise ValueError(
                f"transfer.source = {self.source!r} is set but transfer.mode = none; "
                "set transfer.mode=finetune or transfer.mode=zero_shot"
            )


@dataclass
class TrainConfig:
    """The primary config of ``sim2real-train`` (``conf/config.yaml``)."""

    seed: int = 0  #: seeds python, numpy (also tianshou's exploration), torch and the environment
    train: TrainSection = field(default_factory=TrainSection)
    eval: EvalSection = field(default_factory=EvalSection)
    resume: str | None = None  #: a run dir to continue (``sim2real-train resume=<run dir>``)
    output: OutputSection = field(default_factory=OutputSection)
    torch_threads: int = 1  #: torch.set_num_threads; 1 is fastest for these tiny networks
    #: the environment: the built-in arena (default) or a Gymnasium task (``task=pendulum``)
    task: TaskParams = field(default_factory=TaskParams)
    transfer: TransferSection = field(default_factory=TransferSection)
    arena: ArenaParams = MISSING
    case: Case = MISSING
    detection: DetectionParams = MISSING
    backend: Any = MISSING
    algo: Any = MISSING

    def __post_init__(self) -> None:
        if self.torch_threads < 1:
            raise ValueError(f"torch_threads = {self.torch_threads} must be at least 1")


@dataclass
class EvalAppConfig:
    """The primary config of ``sim2real-eval`` (``conf/eval.yaml``): which run to test, on which backend."""

    run: str = MISSING  #: the trained run dir whose final agent is tested
    seed: int | None = None  #: seeds the test episodes; None = the run's own seed
    eval: EvalSection = field(default_factory=EvalSection)
    output: OutputSection = field(default_factory=OutputSection)
    torch_threads: int = 1
    backend: Any = MISSING


def _ros_params_class() -> type | None:
    """RosParams when :mod:`sim2real.robots.ros.params` exists (it needs no ROS libraries), else None."""
    try:
        return importlib.import_module("sim2real.robots.ros.params").RosParams
    except (ImportError, AttributeError):
        return None


def _option_value(group: str, option: str, key: str, depth: int = 0) -> Any:
    """``key`` of the packaged option ``conf/<group>/<option>.yaml``, following its defaults list within the group."""
    resource = files("sim2real.conf").joinpath(group, f"{option}.yaml")
    data = yaml.safe_load(resource.read_text()) or {}
    if key in data or depth > 8:
        return data.get(key)
    for parent in data.get("defaults", []):
        if isinstance(parent, str) and files("sim2real.conf").joinpath(group, f"{parent}.yaml").is_file():
            return _option_value(group, parent, key, depth + 1)
    return None


def packaged_options(group: str) -> list[str]:
    """Names of the packaged options of a config group (``conf/<group>/*.yaml``)."""
    folder = files("sim2real.conf").joinpath(group)
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def algo_schemas() -> dict[str, type]:
    """Packaged algo option -> its parameter dataclass (by the option's ``name``), where that module imports."""
    schemas = {}
    for option in packaged_options("algo"):
        try:
            schemas[option] = params_class(str(_option_value("algo", option, "name")))
        except (ImportError, AttributeError, KeyError):
            continue
    return schemas


def backend_schemas() -> dict[str, type]:
    """Packaged backend option -> SimParams (``kind: sim``) or RosParams (``kind: ros``, once importable)."""
    classes = {"sim": SimParams, "ros": _ros_params_class()}
    kinds = {option: _option_value("backend", option, "kind") or "sim" for option in packaged_options("backend")}
    return {option: classes[kind] for option, kind in kinds.items() if classes.get(kind) is not None}


def run_name(algo: str, task: str, env_id: str | None, case: str, backend: str) -> str:
    """The run dir name's middle part: ``<algo>_<case>_<backend>``; a Gymnasium task: ``<algo>_<task>_gym``."""
    return "_".join([algo, *run_labels(task=task, env_id=env_id, case=case, backend=backend)])


def register_configs(store: ConfigStore | None = None) -> ConfigStore:
    """Register the primary schema, the group schemas and the ``sim2real.run_name`` resolver (idempotent)."""
    if not OmegaConf.has_resolver("sim2real.run_name"):
        OmegaConf.register_new_resolver("sim2real.run_name", run_name)
    cs = store or ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalAppConfig)
    for option, cls in algo_schemas().items():
        cs.store(group="algo_schema", name=option, node=cls)
    for option, cls in backend_schemas().items():
        cs.store(group="backend_schema", name=option, node=cls)
    return cs
