"""One source of defaults: every packaged option, and each primary config, states only its name and what differs
from what it inherits (its schema dataclass's defaults, then the options in its defaults list)."""

from __future__ import annotations

import dataclasses
from importlib.resources import files
from typing import Any

import pytest
import yaml
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from sim2real.experiment.config.presets import preset
from sim2real.experiment.config.schema import EvalAppConfig, TrainConfig, packaged_options, register_configs

CONF = files("sim2real.conf")
#: where each group's options land in the composed config
PACKAGES = {"gap": "backend.gap"}
GROUPS = sorted(p.name for p in CONF.iterdir() if p.is_dir() and p.name not in ("hydra", "__pycache__"))


@pytest.fixture(scope="module", autouse=True)
def _hydra():
    register_configs()
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        yield


def _flat(values: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(values, dict):
        return {prefix: values}
    return {
        k: v for name, value in values.items() for k, v in _flat(value, f"{prefix}.{name}" if prefix else name).items()
    }


def _schema_defaults(cls: type) -> dict[str, Any]:
    """The defaults of dataclass ``cls`` as plain values (``???`` where there is none)."""
    node = OmegaConf.structured(cls)
    return OmegaConf.to_container(node, resolve=False, enum_to_str=True)  # type: ignore[return-value]


def _inherited(group: str, option: str, raw: dict[str, Any]) -> dict[str, Any]:
    """What ``group=option`` gets before its own keys: its schema's defaults, then the parent options."""
    package = PACKAGES.get(group, group)
    node = OmegaConf.select(compose("config", overrides=[f"{group}={option}"]), package)
    base = _schema_defaults(OmegaConf.get_type(node))  # type: ignore[arg-type]
    for entry in raw.get("defaults", []):
        name = entry.split("@")[0] if isinstance(entry, str) else None
        if name and name != "_self_" and not name.startswith("/schema/"):
            base.update(preset(group, name))
    return base


def _restated(own: dict[str, Any], base: dict[str, Any]) -> list[str]:
    flat_base = _flat(base)
    return sorted(k for k, v in _flat(own).items() if k in flat_base and flat_base[k] == v)


def test_every_group_is_covered():
    assert {"algo", "arena", "backend", "case", "detection", "gap", "task"} <= set(GROUPS)


@pytest.mark.parametrize(("group", "option"), [(g, o) for g in GROUPS for o in packaged_options(g)])
def test_an_option_restates_no_inherited_value(group, option):
    raw = yaml.safe_load(CONF.joinpath(group, f"{option}.yaml").read_text()) or {}
    own = {k: v for k, v in raw.items() if k not in ("defaults", "name")}
    restated = _restated(own, _inherited(group, option, raw))
    assert not restated, f"conf/{group}/{option}.yaml restates inherited values: {restated}"


@pytest.mark.parametrize(("config", "schema"), [("config", TrainConfig), ("eval", EvalAppConfig)])
def test_a_primary_config_restates_no_schema_default(config, schema):
    raw = yaml.safe_load(CONF.joinpath(f"{config}.yaml").read_text())
    own = {k: v for k, v in raw.items() if k not in ("defaults", "hydra")}
    restated = _restated(own, {f.name: v for f in dataclasses.fields(schema) if (v := _default(f)) is not NONE})
    assert not restated, f"conf/{config}.yaml restates defaults of {schema.__name__}: {restated}"


#: a field without a default
NONE = object()


def _default(f: dataclasses.Field[Any]) -> Any:
    """A field's default as plain values; NONE where it has none (``MISSING``)."""
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return OmegaConf.to_container(OmegaConf.structured(value)) if dataclasses.is_dataclass(value) else value
    if f.default is dataclasses.MISSING or f.default == "???":
        return NONE
    return f.default
