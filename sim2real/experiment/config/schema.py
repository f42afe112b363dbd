"""Hydra structured configs of ``sim2real-train``: the same dataclasses the code builds, registered as schemas.

Composition validates every group against its dataclass (types, unknown keys), before a run starts:

- ``arena``, ``case``, ``task`` and the run's own sections: typed fields of the primary schema :class:`TrainConfig`.
- ``algo``, ``backend`` and ``detection``: each option's defaults list starts from its schema, registered under
  ``schema/<group>/<name>`` (the algorithm's params dataclass from :mod:`sim2real.agents.registry`, ``SimParams``,
  ``RosParams``, ``DetectionParams``), or from another option that does. An option added with ``--config-dir``
  that names no schema is validated when the run starts, before anything is written.

Range checks (negative lr, epsilon outside [0, 1], zero episodes) live in each dataclass's ``__post_init__``; the
CLI runs them by building every parameter object before anything is written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import StrEnum
from importlib.resources import files
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from sim2real.agents.registry import ALGORITHMS, params_class
from sim2real.core.checks import at_least, at_most, non_negative, one_of, require
from sim2real.envs.gym_task import TaskParams, run_labels
from sim2real.robots.ros.params import RosParams
from sim2real.robots.sim import SimParams
from sim2real.sensing.detection import DetectionParams
from sim2real.world.build import ArenaParams
from sim2real.world.case import Case


@dataclass
class TrainSection:
    """``train.*``: the training phase."""

    #: training episodes; null = the algorithm's own default, ``algo.train_episodes`` (Deep PILCO 30, DQL and
    #: random 400: the paper stopped its real-robot DQL runs at 400)
    episodes: int | None = None

    def __post_init__(self) -> None:
        at_least("train.episodes", self.episodes, 1, optional=True)


@dataclass
class EvalSection:
    """``eval.*``: the test phase after training."""

    episodes: int = 10  #: one-episode tests of the final greedy policy (the paper ran ten); 0 skips the phase

    def __post_init__(self) -> None:
        non_negative("eval.episodes", self.episodes)


@dataclass
class OutputSection:
    """``output.*``: what the run prints (files are always written)."""

    progress: bool = True  #: a tqdm bar over episodes when stderr is a terminal, plain lines otherwise
    log_every: int = 10  #: without a bar, a plain progress line every N episodes (and the last); 0: none
    #: simulated backends: at least this many seconds of wall clock between checkpoints (0: after every episode);
    #: a robot's run checkpoints after every episode whatever this says, and every run after its first episode and
    #: at the end of each phase. A stop cuts the files back to the last checkpoint; resume runs the episodes after
    #: it again, to the same rows. Studies set 30: a DQL checkpoint holds its whole replay buffer, and writing one
    #: after every episode is a large share of a simulated DQL run's time (measured in the throughput results)
    checkpoint_every_s: float = 0.0

    def __post_init__(self) -> None:
        non_negative("output.log_every", self.log_every)
        non_negative("output.checkpoint_every_s", self.checkpoint_every_s)


class TransferMode(StrEnum):
    """``transfer.mode``: learn from scratch, continue a trained run's agent, or only test it."""

    none = "none"
    finetune = "finetune"
    zero_shot = "zero_shot"


@dataclass
class TransferSection:
    """``transfer.*``: start from the final agent of another run (policy transfer, e.g. simulator to twin).

    Attributes:
        mode: ``none`` (learn from scratch), ``finetune`` (load the source run's final agent, then train
            ``train.episodes`` episodes and test), ``zero_shot`` (load it and run only the ``eval.episodes`` test
            episodes: nothing is learnt).
        source: the trained run's directory, or a folder holding runs (the one with this run's ``algo.name``,
            ``case.name`` and ``seed`` is taken, so a multirun can pair every job with its source).
    """

    mode: TransferMode = TransferMode.none
    source: str | None = None

    def __post_init__(self) -> None:
        one_of("transfer.mode", self.mode, TransferMode)
        require(
            self.mode == "none" or bool(self.source),
            f"transfer.mode = {self.mode} needs transfer.source=<run dir or folder of runs>",
        )
        require(
            self.mode != "none" or not self.source,
            f"transfer.source = {self.source!r} is set but transfer.mode = none; "
            "set transfer.mode=finetune or transfer.mode=zero_shot",
        )


#: seeds go to numpy's legacy generator and tianshou's replay buffer, which take 32-bit seeds
MAX_SEED = 2**32 - 1


def max_torch_threads() -> int:
    """The most torch threads a run may ask for: four per core of this machine (more only thrash, and a huge
    number exhausts the machine's thread limit for every process on it)."""
    return 4 * (os.cpu_count() or 1)


def check_torch_threads(value: int) -> None:
    at_least("torch_threads", value, 1)
    at_most("torch_threads", value, max_torch_threads(), why=f"4 per core of this machine's {os.cpu_count()} cores")


@dataclass
class TrainConfig:
    """The primary config of ``sim2real-train`` (``conf/config.yaml``)."""

    seed: int = 0  #: seeds python, numpy (tianshou's exploration), torch, the replay buffer and the environment
    train: TrainSection = field(default_factory=TrainSection)
    eval: EvalSection = field(default_factory=EvalSection)
    resume: str | None = None  #: a run dir to continue (``sim2real-train resume=<run dir>``)
    #: set the run up and compile what it compiles (Deep PILCO's rollout, into ``algo.compile_cache``), then stop
    #: without running an episode or keeping a run dir: warms the compile cache once (``make warm``)
    compile_only: bool = False
    output: OutputSection = field(default_factory=OutputSection)
    torch_threads: int = 1  #: torch.set_num_threads; 1 is fastest for these tiny networks
    #: torch.set_flush_denormal: trained networks produce denormal floats, which slow Deep PILCO's fits on x86
    torch_flush_denormal: bool = True
    #: the environment: the built-in arena (default) or a Gymnasium task (``task=pendulum``)
    task: TaskParams = field(default_factory=TaskParams)
    transfer: TransferSection = field(default_factory=TransferSection)
    arena: ArenaParams = MISSING  #: the field: walls, obstacles, zones and the decision grid
    case: Case = MISSING  #: where the robot starts, where the enemies stand, how many to see
    detection: DetectionParams = MISSING  #: the LiDAR enemy detector
    backend: Any = MISSING  #: what executes the moves: a simulator (``sim``, ``twin``) or a robot (``ros*``)
    algo: Any = MISSING  #: the learning algorithm and its settings

    def __post_init__(self) -> None:
        check_torch_threads(self.torch_threads)
        require(
            0 <= self.seed <= MAX_SEED,
            f"seed = {self.seed} must lie in 0..{MAX_SEED} (numpy and tianshou take 32-bit seeds)",
        )


@dataclass
class EvalAppConfig:
    """The primary config of ``sim2real-eval`` (``conf/eval.yaml``): which run to test, on which backend."""

    run: str = MISSING  #: the trained run dir whose final agent is tested
    seed: int | None = None  #: seeds the test episodes; None = the run's own seed
    eval: EvalSection = field(default_factory=EvalSection)
    output: OutputSection = field(default_factory=OutputSection)
    torch_threads: int = 1  #: torch.set_num_threads, as in sim2real-train
    torch_flush_denormal: bool = True  #: torch.set_flush_denormal, as in sim2real-train
    backend: Any = MISSING  #: where the run's agent is tested (default ``twin``)

    def __post_init__(self) -> None:
        check_torch_threads(self.torch_threads)


def packaged_options(group: str) -> list[str]:
    """Names of the packaged options of a config group (``conf/<group>/*.yaml``)."""
    folder = files("sim2real.conf").joinpath(group)
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def run_name(algo: str, task: str, env_id: str | None, case: str, backend: str) -> str:
    """The run dir name's middle part: ``<algo>_<case>_<backend>``; a Gymnasium task: ``<algo>_<task>_gym``."""
    return "_".join([algo, *run_labels(task=task, env_id=env_id, case=case, backend=backend)])


def register_configs(store: ConfigStore | None = None) -> ConfigStore:
    """Register the primary schemas, the option schemas and the ``sim2real.run_name`` resolver (idempotent).

    Every packaged option names its schema in its own defaults list (``/schema/<group>/<name>@_here_``) or
    inherits another option's (``defaults: [ros, _self_]``), so composition checks types and unknown keys of
    every group and fills every key the option leaves out from its dataclass: the YAML holds only what differs.
    """
    if not OmegaConf.has_resolver("sim2real.run_name"):
        OmegaConf.register_new_resolver("sim2real.run_name", run_name)
    cs = store or ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalAppConfig)
    for name in ALGORITHMS:  # conf/algo/<option>.yaml: defaults: [/schema/algo/<name>@_here_, _self_]
        cs.store(group="schema/algo", name=name, node=params_class(name))
    cs.store(group="schema/backend", name="sim", node=SimParams)
    cs.store(group="schema/backend", name="ros", node=RosParams)
    cs.store(group="schema/detection", name="default", node=DetectionParams)
    return cs
