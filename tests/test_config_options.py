"""One source of defaults: every packaged option states only its name and what differs from its defaults list."""

from __future__ import annotations

import re
from importlib.resources import files
from pathlib import Path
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


README = Path(__file__).resolve().parents[1] / "README.md"
#: "| `key` | `value` | meaning |" and "| `key` / `key2` | `v` / `v2` | ..." rows of the README's parameter tables
ROW = re.compile(r"^\| (`[^|]+`) \| (`[^|]*`) \|")


def _readme_defaults(section: str) -> list[tuple[str, Any]]:
    """(key, default) from the tables headed ``| ... key | default | ...`` under the README heading ``section``."""
    text = README.read_text().split(f"\n{section}\n", 1)[1]
    rows, in_table = [], False
    for line in text.splitlines():
        if line.startswith("#"):
            break
        if line.startswith("|") and "key |" in line and "| default |" in line:
            in_table = True
        elif not line.startswith("|"):
            in_table = False
        elif in_table and (match := ROW.match(line)):
            keys = [k.strip().strip("`") for k in match.group(1).split("/")]
            values = [v.strip().strip("`") for v in match.group(2).split(" / ")]
            rows += [(k, yaml.safe_load(v)) for k, v in zip(keys, values, strict=True)]
    return rows


def _composed_defaults(algo: str) -> Any:
    from hydra import compose, initialize_config_module

    register_configs()
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        return compose(config_name="config", overrides=[f"algo={algo}"])


@pytest.mark.parametrize(
    ("section", "algo"),
    [("### Configuration", "dqn"), ("### Deep Q-Learning (`algo=dqn`)", "dqn"), ("### What it does", "pilco")],
)
def test_the_readme_parameter_tables_give_the_composed_defaults(section, algo):
    cfg = _composed_defaults(algo)
    rows = _readme_defaults(section)
    assert len(rows) >= 8, f"no parameter table found under {section!r}"
    wrong = {
        key: (value, OmegaConf.select(cfg, key))
        for key, value in rows
        if not str(value).startswith("${") and OmegaConf.select(cfg, key) != value
    }
    assert not wrong, f"README {section}: key: (README, config) {wrong}"
