"""Reading the packaged YAML presets (``conf/<group>/<name>.yaml``) into typed parameter objects.

Hydra composes the same files for ``sim2real-train``; this module serves Python users (``gym.make``) and tests.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib.resources import files
from typing import Any, TypeVar

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

T = TypeVar("T")


class ConfigError(ValueError):
    """A bad configuration value; the message names the key."""


def preset(group: str, name: str) -> dict[str, Any]:
    """The plain contents of ``conf/<group>/<name>.yaml`` without its Hydra ``defaults`` list."""
    resource = files("sim2real.conf").joinpath(group, f"{name}.yaml")
    if not resource.is_file():
        available = sorted(
            p.name.removesuffix(".yaml")
            for p in files("sim2real.conf").joinpath(group).iterdir()
            if p.name.endswith(".yaml")
        )
        raise ConfigError(f"there is no {group} preset {name!r}; available: {available}")
    data = yaml.safe_load(resource.read_text()) or {}
    data.pop("defaults", None)
    return data


def build_params(cls: type[T], values: Mapping[str, Any] | Any, key: str) -> T:
    """Validate ``values`` against dataclass ``cls`` (types, unknown keys, ranges) and build it.

    Raises:
        ConfigError: naming ``key`` and the offending field.
    """
    if isinstance(values, cls):
        return values
    try:
        merged = OmegaConf.merge(OmegaConf.structured(cls), OmegaConf.create(dict(values)))
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except OmegaConfBaseException as err:
        raise ConfigError(f"{key}: {str(err).splitlines()[0]} (full key: {key}.{err.full_key})") from err
    except ValueError as err:
        raise ConfigError(f"{key}: {err}") from err
