"""The configuration reference is generated from the schemas: every key of every packaged option is in it, with its
type, its default and a meaning, and each option's column gives what composing that option gives."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_module
from omegaconf import DictConfig, OmegaConf

from sim2real.experiment.config.reference import (
    GROUP_PACKAGES,
    field_meanings,
    format_value,
    group_tables,
    primary_table,
    reference_markdown,
)
from sim2real.experiment.config.schema import packaged_options, register_configs
from sim2real.robots.gap_params import GapParams

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module", autouse=True)
def _hydra():
    register_configs()
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        yield


def _composed(config: str, overrides: list[str]) -> DictConfig:
    extra = ["run=RUN_DIR"] if config == "eval" else []
    return compose(config_name=config, overrides=[*extra, *overrides])


def _leaves(node: Any, prefix: str) -> dict[str, Any]:
    """Dotted key -> value of every leaf (a mapping-valued field such as arena.obstacles is one leaf)."""
    out: dict[str, Any] = {}
    for key, value in node.items():
        full = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and full not in ("arena.obstacles", "arena.zones", "task.env_kwargs"):
            out |= _leaves(value, full)
        else:
            out[full] = value
    return out


def _rows(group: str) -> dict[tuple[str, str], Any]:
    """(option, key) -> the reference row, for every option of the group."""
    return {(option, row.key): row for table in group_tables(group) for option in table.options for row in table.rows}


@pytest.mark.parametrize("group", sorted(GROUP_PACKAGES))
def test_every_key_of_every_option_is_in_the_reference_with_its_composed_value(group):
    package = GROUP_PACKAGES[group]
    rows = _rows(group)
    for option in packaged_options(group):
        node = OmegaConf.select(_composed("config", [f"{group}={option}"]), package)
        composed = _leaves(OmegaConf.to_container(node, resolve=False, enum_to_str=True), package)
        for key, value in composed.items():
            if f"{package}.gap" == key.rsplit(".", 1)[0] and group != "gap":
                continue  # the gap group's own keys, in its own table
            assert (option, key) in rows, f"{group}={option}: {key} is missing from the reference"
            row = rows[option, key]
            shown = row.options.get(option, row.default)
            assert shown == value, f"{group}={option}: {key} shows {shown!r}, composing gives {value!r}"
            assert row.meaning, f"{key} has no meaning (a #: comment or an Attributes: entry)"


@pytest.mark.parametrize("config", ["config", "eval"])
def test_every_key_of_the_primary_configs_is_in_the_reference(config):
    composed = _composed(config, [])
    plain = OmegaConf.to_container(composed, resolve=False, enum_to_str=True)
    own = {k: v for k, v in plain.items() if k not in (*GROUP_PACKAGES, "hydra")}
    rows = {row.key: row for row in primary_table(config).rows}
    for key, value in _leaves(own, "").items():
        if key == "run":
            continue  # sim2real-eval's required key: the test composes it with a placeholder
        row = rows[key]
        assert row.options.get(f"conf/{config}.yaml", row.default) == value, key
        assert row.meaning, key


def test_meanings_come_from_the_attributes_section_and_doc_comments():
    meanings = field_meanings(GapParams)
    assert meanings["seed"].startswith("draws the field")
    assert "fraction of distance" in meanings["range_noise"]  # a continuation line joined


def test_values_are_written_as_on_the_command_line():
    assert [format_value(v) for v in (None, True, [128, 128], 0.001, "auto")] == [
        "null",
        "true",
        "[128, 128]",
        "0.001",
        "auto",
    ]


def test_an_option_column_shows_only_what_the_option_changes():
    text = reference_markdown("algo")
    row = next(line for line in text.splitlines() if line.startswith("| `algo.hidden_sizes` |"))
    assert "`[128, 128]`" in row and "`[16, 16]`" in row  # the default, and dqn_real's change
    lr = next(line for line in text.splitlines() if line.startswith("| `algo.lr` |"))
    assert lr.count("`0.001`") == 1


MARKER = re.compile(r"^\{\{ config-reference (\S+) \}\}$", re.MULTILINE)
#: a hand-written parameter table: a header row with a "default" column
PARAMETER_TABLE = re.compile(r"^\|.*\| default \|", re.MULTILINE)


def test_the_configuration_page_generates_every_group_and_no_page_writes_a_parameter_table_by_hand():
    page = (DOCS / "guide/configuration.md").read_text()
    assert set(MARKER.findall(page)) == {"config", "eval", *GROUP_PACKAGES}
    hand_written = [
        str(path.relative_to(DOCS))
        for path in DOCS.rglob("*.md")
        if PARAMETER_TABLE.search(path.read_text()) and path.name != "plots.md"  # sim2real-plot's options
    ]
    assert not hand_written, f"parameter tables written by hand (generate them): {hand_written}"
