"""Validation of a run's config, in one place: the composed config becomes typed sections, or an error naming the key.

:func:`validate` builds every parameter object once (types, unknown keys, non-finite numbers, ranges, the run's
own cross-checks) and returns :class:`RunSections`; the factory (:mod:`sim2real.experiment.factory`) builds the
run from those alone and never goes back to the raw config.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sim2real.agents.base import AlgorithmParams
from sim2real.agents.registry import params_class
from sim2real.core.errors import ConfigError
from sim2real.envs.gym_task import TaskParams
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.config.schema import EvalSection, OutputSection, TrainConfig, TrainSection, TransferSection
from sim2real.robots.ros.params import RosParams
from sim2real.robots.sim import SimParams
from sim2real.world.arena import ArenaError

#: the params of a backend: the simulator's (``kind: sim``) or a robot's through rosbridge (``kind: ros``)
BackendParams = SimParams | RosParams

#: the errors a bad config value raises while it is being checked or turned into objects
BAD_VALUE = (ConfigError, ArenaError, OmegaConfBaseException, ValueError)


class RunSetupError(ValueError):
    """A configuration that cannot run: the message names the key."""


def backend_params(values: str | Mapping[str, object] | BackendParams) -> BackendParams:
    """The validated params of the backend ``values`` describe (a preset name, plain values or params):
    ``SimParams`` for ``kind: sim``, ``RosParams`` for ``kind: ros``.

    Raises:
        ConfigError: an unknown kind or a bad value, naming the key.
    """
    if isinstance(values, SimParams | RosParams):
        return build_params(type(values), values, "backend")
    plain = preset("backend", values) if isinstance(values, str) else dict(values)
    kind = plain.get("kind", "sim")
    if kind == "sim":
        return build_params(SimParams, plain, "backend")
    if kind == "ros":
        return build_params(RosParams, plain, "backend")
    raise ConfigError(f"backend.kind = {kind!r} is unknown; use 'sim' or 'ros'")


@dataclass(frozen=True)
class RunSections:
    """A run's config, validated and typed.

    Attributes:
        config: every typed section of :class:`TrainConfig` (seed, train, eval, output, torch settings, task,
            transfer, arena, case, detection); its ``backend`` and ``algo`` are the plain values the two typed
            fields below were built from.
        backend: the backend's params (``SimParams`` or ``RosParams``).
        algo: the algorithm's params dataclass (:mod:`sim2real.agents.registry`).
    """

    config: TrainConfig
    backend: BackendParams
    algo: AlgorithmParams

    @property
    def train(self) -> TrainSection:
        return self.config.train

    @property
    def train_episodes(self) -> int:
        """``train.episodes``, or where it is null the algorithm's own default (``algo.train_episodes``)."""
        episodes = self.config.train.episodes
        return self.algo.train_episodes if episodes is None else episodes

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

    @property
    def seed(self) -> int:
        return self.config.seed


def _plain(cfg: DictConfig) -> dict[str, object]:
    """The config as plain values, interpolations resolved, without Hydra's own section."""
    values = cast(dict[str, object], OmegaConf.to_container(cfg, resolve=True))
    return {key: value for key, value in values.items() if key != "hydra"}


def _mandatory_keys(values: object, prefix: str) -> list[str]:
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
    try:
        _check_mandatory(cfg)
        config = build_params(TrainConfig, _plain(cfg), "")
        if config.transfer.mode == "zero_shot" and config.eval.episodes < 1:
            raise ConfigError("transfer.mode = zero_shot only tests the source's agent: eval.episodes must be >= 1")
        algo = dict(config.algo)
        return RunSections(
            config=config,
            backend=backend_params(dict(config.backend)),
            algo=build_params(params_class(str(algo.get("name"))), algo, "algo"),
        )
    except KeyError as err:
        raise RunSetupError(str(err.args[0])) from err
    except BAD_VALUE as err:
        raise RunSetupError(str(err)) from err
