"""Config values into typed parameter objects: the packaged presets (``conf/<group>/<name>.yaml``, composed as
Hydra composes them for ``sim2real-train``) and the validation every params dataclass goes through."""

from __future__ import annotations

import copy
import dataclasses
import math
import typing
from collections.abc import Hashable, Mapping
from functools import cache
from importlib.resources import files
from typing import Any, TypeVar, cast

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sim2real.core.errors import ConfigError
from sim2real.core.stopping import stop_signals_deferred

T = TypeVar("T")


#: Field metadata of a float field that may be infinite (NaN never is): ``field(default=..., metadata=ALLOW_INF)``.
ALLOW_INF: Mapping[str, bool] = {"allow_inf": True}


#: the package a group's options compose into, where it is not the group itself (their ``# @package`` line)
_PACKAGES = {"gap": "backend.gap"}


def preset(group: str, name: str) -> dict[str, Any]:
    """The option ``conf/<group>/<name>.yaml`` as Hydra composes it for ``sim2real-train``, as plain values (every
    key): its own keys over what it inherits (another option of the group, its schema dataclass's defaults)."""
    if not files("sim2real.conf").joinpath(group, f"{name}.yaml").is_file():
        folder = files("sim2real.conf").joinpath(group)
        available = sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))
        raise ConfigError(f"there is no {group} preset {name!r}; available: {available}")
    return copy.deepcopy(_composed_option(group, name))


@cache
def _composed_option(group: str, name: str) -> dict[str, Any]:
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from sim2real.experiment.config.schema import register_configs

    register_configs()
    with stop_signals_deferred():  # a stop inside Hydra's file reading would surface as its own clean-up's error
        if GlobalHydra.instance().is_initialized():  # inside sim2real-train: compose with the app's search path
            composed = compose(config_name=f"{group}/{name}")
        else:
            with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
                composed = compose(config_name=f"{group}/{name}")
    node = OmegaConf.select(composed, _PACKAGES.get(group, group))
    values: dict[str, Any] = OmegaConf.to_container(node, resolve=False, enum_to_str=True)  # type: ignore[assignment]
    if (schema := _primary_schema(group)) is None:
        return values
    # as the primary config types it: its schema's defaults under the option's keys (a ``???`` kept as given)
    defaults = OmegaConf.to_container(OmegaConf.structured(schema), resolve=False, enum_to_str=True)
    return _overlay(defaults, values)  # type: ignore[arg-type]


def _overlay(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``top``'s values over it, mapping by mapping."""
    merged = dict(base)
    for key, value in top.items():
        below = merged.get(key)
        merged[key] = _overlay(below, value) if isinstance(below, dict) and isinstance(value, dict) else value
    return merged


def _primary_schema(group: str) -> type | None:
    """The dataclass the primary config gives ``group`` (``case``: ``Case``), for the groups whose options name no
    schema of their own (arena, case, task, gap); None for the others."""
    from sim2real.experiment.config.schema import TrainConfig
    from sim2real.robots.sim import SimParams

    hints = {**typing.get_type_hints(TrainConfig), "gap": typing.get_type_hints(SimParams)["gap"]}
    hint = hints.get(group)
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


def build_params(cls: type[T], values: Mapping[str, Any] | Any, key: str) -> T:
    """Validate ``values`` against dataclass ``cls`` (types, unknown keys, finite numbers, ranges) and build it.

    Every float in ``values`` (nested dataclasses, lists and mappings included) must be finite before the
    dataclass's own range checks run; a field declared with ``metadata=ALLOW_INF`` may be +-inf, never NaN. A
    value left as ``???`` (OmegaConf's "must be given") is refused instead of falling back to the default.

    ``key`` is where ``values`` sit in the run's config (``"algo"``, ``"backend.lidar"``; ``""`` for the root).

    Raises:
        ConfigError: naming ``key`` and the offending field (the full dotted key).
    """
    if isinstance(values, cls):
        _check_finite(dataclasses.asdict(values), key, _inf_allowed(cast(Hashable, cls), key))  # type: ignore[call-overload]
        return values
    plain = dict(values)
    _check_given(plain, key)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(cls), OmegaConf.create(plain))
        _check_finite(OmegaConf.to_container(merged, resolve=True), key, _inf_allowed(cast(Hashable, cls), key))
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except OmegaConfBaseException as err:
        where = f"{key}: " if key else ""
        raise ConfigError(f"{where}{str(err).splitlines()[0]} (full key: {_join(key, err.full_key)})") from err
    except ConfigError:
        raise
    except ValueError as err:
        raise ConfigError(_named(key, str(err))) from err


def _named(key: str, message: str) -> str:
    """``message`` naming ``key`` once: prefixed with it unless it already starts with that key (``algo.lr = ...``)."""
    if not key or message.startswith((f"{key} ", f"{key}.", f"{key}[")):
        return message
    return f"{key}: {message}"


def _join(key: str, name: object) -> str:
    """The dotted key of ``name`` under ``key`` (``key`` empty: the root)."""
    return f"{key}.{name}" if key else str(name)


def _check_given(values: Any, key: str) -> None:
    """Refuse OmegaConf's mandatory marker ``???``: merged over a default it would silently keep the default."""
    if isinstance(values, Mapping):
        for name, value in values.items():
            _check_given(value, _join(key, name))
    elif isinstance(values, list | tuple):
        for i, value in enumerate(values):
            _check_given(value, f"{key}[{i}]")
    elif values == "???":
        raise ConfigError(f"{key} = ??? must be given (there is no default): add {key}=<value> to the command line")


def _check_finite(values: Any, key: str, allowed: frozenset[str]) -> None:
    """Raise ConfigError naming the first NaN or infinite float in ``values`` (inf only where ``allowed``)."""
    if isinstance(values, Mapping):
        for name, value in values.items():
            _check_finite(value, _join(key, name), allowed)
    elif isinstance(values, list | tuple):
        for i, value in enumerate(values):
            _check_finite(value, f"{key}[{i}]", allowed)
    elif isinstance(values, float) and not math.isfinite(values):
        if math.isinf(values) and key in allowed:
            return
        raise ConfigError(f"{key} = {values} must be a finite number")


@cache
def _inf_allowed(cls: Hashable, key: str) -> frozenset[str]:
    """Full keys of the fields of ``cls`` (and of its nested dataclasses) declared with ``metadata=ALLOW_INF``."""
    if not dataclasses.is_dataclass(cls):
        return frozenset()
    hints = typing.get_type_hints(cls)
    allowed: set[str] = set()
    for f in dataclasses.fields(cls):
        if f.metadata.get("allow_inf"):
            allowed.add(_join(key, f.name))
        nested = hints.get(f.name)
        if isinstance(nested, type) and dataclasses.is_dataclass(nested):
            allowed |= _inf_allowed(nested, _join(key, f.name))
    return frozenset(allowed)
