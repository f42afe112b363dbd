"""One source of defaults: every packaged option states only its name and what differs from its defaults list."""

from __future__ import annotations

from importlib.resources import files
from typing import Any

import pytest
import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from sim2real.experiment.config.presets import preset
from sim2real.experiment.config.schema import register_configs

CONF = files("sim2real.conf")


def _options_with_defaults() -> list[tuple[str, str]]:
    """(group, option) of every packaged option with a defaults list (a schema dataclass or a parent option)."""
    return sorted(
        (group.name, option.name.removesuffix(".yaml"))
        for group in CONF.iterdir()
        if group.is_dir() and group.name != "hydra"
        for option in group.iterdir()
        if option.name.endswith(".yaml") and "defaults" in (yaml.safe_load(option.read_text()) or {})
    )


def _inherited(group: str, parents: list[str]) -> dict[str, Any]:
    """What the option's defaults list gives before its own keys: schema defaults, then parent options."""
    register_configs()
    base: dict[str, Any] = {}
    for entry in parents:
        name = entry.split("@")[0]
        if name.startswith("/schema/"):
            node = ConfigStore.instance().load(name.removeprefix("/") + ".yaml").node
            base.update(OmegaConf.to_container(node, resolve=False, enum_to_str=True))  # type: ignore[arg-type]
        else:
            base.update(preset(group, name))
    return base


def test_every_schema_backed_group_is_covered():
    covered = {group for group, _ in _options_with_defaults()}
    assert {"algo", "backend", "detection"} <= covered


@pytest.mark.parametrize(("group", "option"), _options_with_defaults())
def test_an_option_restates_no_inherited_value(group, option):
    raw = yaml.safe_load(CONF.joinpath(group, f"{option}.yaml").read_text())
    parents = [d for d in raw["defaults"] if d != "_self_"]
    base = _inherited(group, parents)
    restated = sorted(k for k, v in raw.items() if k not in ("defaults", "name") and k in base and base[k] == v)
    assert not restated, f"conf/{group}/{option}.yaml restates inherited values: {restated}"
