"""The configuration reference, generated from the schemas: every key, its type, default and meaning.

One source: a key's type and default come from its dataclass field, its meaning from the field's ``#:`` comment
(on the line above the field or at the end of its line) or from the ``Attributes:`` section of the class
docstring, and each packaged option's values from composing it as ``sim2real-train`` does (Hydra). The docs site
renders :func:`reference_markdown` into its configuration page (``docs/hooks.py``).
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import re
import typing
from dataclasses import dataclass
from functools import cache
from typing import Any

import yaml
from omegaconf import MISSING, DictConfig, OmegaConf

from sim2real.experiment.config.schema import EvalAppConfig, TrainConfig, packaged_options, register_configs

#: each config group and where its options land in the composed config
GROUP_PACKAGES: dict[str, str] = {
    "task": "task",
    "arena": "arena",
    "case": "case",
    "backend": "backend",
    "gap": "backend.gap",
    "detection": "detection",
    "algo": "algo",
}
#: the primary configs: their config file (``conf/<name>.yaml``) and the console script that composes it
PRIMARY: dict[str, str] = {"config": "sim2real-train", "eval": "sim2real-eval"}


@dataclass(frozen=True)
class KeyRow:
    """One configuration key.

    ``options`` maps each option (``dqn_real``) to its value where that differs from ``default``.
    """

    key: str  #: the full dotted key, e.g. ``algo.lr``
    type: str  #: the field's annotation, an enum's choices spelt out (``centre | lower_left``)
    default: Any  #: the dataclass default (``???``: none, the key must be given)
    meaning: str  #: the field's documentation
    options: dict[str, Any]
    group: str | None = None  #: set where the key is a whole config group (``backend.gap``: ``gap``)


@dataclass(frozen=True)
class SchemaTable:
    """The keys of one schema dataclass and the packaged options that compose into it."""

    schema: type
    options: tuple[str, ...]
    rows: tuple[KeyRow, ...]


# --- meanings from the source ---

_FIELD = re.compile(r"^    (\w+)\s*:[^=]")
_TRAILING = re.compile(r"#:\s*(.*)$")
_DOC_COMMENT = re.compile(r"^\s*#:\s?(.*)$")
_ATTRIBUTE = re.compile(r"^(\w+):\s*(.*)$")


@cache
def field_meanings(cls: type) -> dict[str, str]:
    """Field name -> its documentation: the ``Attributes:`` section of the docstring, then ``#:`` comments."""
    meanings = _docstring_attributes(inspect.getdoc(cls) or "")
    above: list[str] = []
    for line in inspect.getsource(cls).splitlines():
        if comment := _DOC_COMMENT.match(line):
            above.append(comment.group(1).strip())
            continue
        if match := _FIELD.match(line):
            trailing = _TRAILING.search(line)
            text = " ".join([*above, trailing.group(1).strip() if trailing else ""]).strip()
            if text:
                meanings[match.group(1)] = text
        above = []
    return meanings


def _docstring_attributes(doc: str) -> dict[str, str]:
    """``name: text`` entries of a Google-style ``Attributes:`` section (continuation lines indented deeper)."""
    lines = doc.splitlines()
    if "Attributes:" not in lines:
        return {}
    meanings: dict[str, str] = {}
    name = None
    for line in lines[lines.index("Attributes:") + 1 :]:
        if line and not line.startswith(" "):
            break  # the next section
        stripped = line.strip()
        entry = _ATTRIBUTE.match(stripped) if line.startswith("    ") and not line.startswith("     ") else None
        if entry:
            name = entry.group(1)
            meanings[name] = entry.group(2)
        elif name and stripped:
            meanings[name] += " " + stripped
    return meanings


# --- types and values ---


def _type_name(cls: type, name: str) -> str:
    """The annotation of field ``name``; an enum as its choices."""
    hint = typing.get_type_hints(cls)[name]
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return " | ".join(str(member.value) for member in hint)
    annotation = cls.__annotations__[name]
    return annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    if f.default is dataclasses.MISSING or f.default == MISSING:
        return MISSING
    return f.default


def format_value(value: Any) -> str:
    """A value as it is written in the YAML files and on the command line (``null``, ``[128, 128]``, ``???``)."""
    if isinstance(value, enum.Enum):
        value = value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000, sort_keys=False).strip()
    return text.removesuffix("\n...").removesuffix("...").strip()


def _plain(value: Any) -> Any:
    """A default as plain YAML values (enums as their value, nested dataclasses as mappings)."""
    if isinstance(value, enum.Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    return value


# --- the tables ---


def _raw(node: DictConfig) -> dict[str, Any]:
    """A composed node as plain values, interpolations left as written (``${algo.train_episodes}``)."""
    return typing.cast(dict[str, Any], OmegaConf.to_container(node, resolve=False, enum_to_str=True))


def schema_rows(cls: type, prefix: str, options: dict[str, DictConfig], *, group_keys: dict[str, str]) -> list[KeyRow]:
    """The keys of dataclass ``cls`` at ``prefix`` (nested dataclasses flattened), each option's differing value.

    ``group_keys`` maps the full keys that hold a config group of their own to the group (one row each, no
    flattening); ``options`` are the composed option nodes (at ``prefix``) by option name.
    """
    hints = typing.get_type_hints(cls)
    meanings = field_meanings(cls)
    rows: list[KeyRow] = []
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if key in group_keys:
            rows.append(KeyRow(key, "group", "", meanings.get(f.name, ""), {}, group=group_keys[key]))
            continue
        hint = hints[f.name]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            nested = {name: node[f.name] for name, node in options.items()}
            rows += schema_rows(hint, key, nested, group_keys=group_keys)
            continue
        default = _plain(_default(f))
        values = {name: _raw(node)[f.name] for name, node in options.items()}
        rows.append(
            KeyRow(
                key=key,
                type=_type_name(cls, f.name),
                default=default,
                meaning=meanings.get(f.name, ""),
                options={name: value for name, value in values.items() if value != default},
            )
        )
    return rows


@cache
def _composed(config: str, overrides: tuple[str, ...]) -> DictConfig:
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    overrides = (*(("run=RUN_DIR",) if config == "eval" else ()), *overrides)  # sim2real-eval's required key
    if GlobalHydra.instance().is_initialized():
        return compose(config_name=config, overrides=list(overrides))
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        return compose(config_name=config, overrides=list(overrides))


def _group_keys(exclude: str | None = None) -> dict[str, str]:
    return {package: group for group, package in GROUP_PACKAGES.items() if group != exclude}


def group_tables(group: str) -> list[SchemaTable]:
    """One table per schema dataclass of ``group`` (``backend``: ``SimParams`` and ``RosParams``)."""
    package = GROUP_PACKAGES[group]
    by_schema: dict[type, dict[str, DictConfig]] = {}
    for option in packaged_options(group):
        node = OmegaConf.select(_composed("config", (f"{group}={option}",)), package)
        by_schema.setdefault(OmegaConf.get_type(node), {})[option] = node  # type: ignore[arg-type]
    keys = {k: g for k, g in _group_keys(exclude=group).items() if k.startswith(f"{package}.")}
    return [
        SchemaTable(schema, tuple(nodes), tuple(schema_rows(schema, package, nodes, group_keys=keys)))
        for schema, nodes in by_schema.items()
    ]


def primary_table(config: str) -> SchemaTable:
    """The run's own keys of a primary config (``config``: sim2real-train, ``eval``: sim2real-eval)."""
    schema = {"config": TrainConfig, "eval": EvalAppConfig}[config]
    node = _composed(config, ())
    source = f"conf/{config}.yaml"
    rows = schema_rows(schema, "", {source: node}, group_keys=_group_keys())
    return SchemaTable(schema, (source,), tuple(rows))


# --- markdown ---


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _code(value: Any) -> str:
    return f"`{_cell(format_value(value))}`"


def render_table(table: SchemaTable, *, option_label: str = "option") -> str:
    """A markdown table: key, type, default, one column per option (only where it differs), meaning."""
    varying = [name for name in table.options if any(name in row.options for row in table.rows)]
    labels = [f"{option_label} `{name}`".strip() for name in varying]
    header = ["key", "type", "default", *labels, "meaning"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in table.rows:
        if row.group is not None:
            default = f"see [`{row.group}`](#{row.group})"
            cells = [f"`{row.key}`", "group", default, *["" for _ in varying], _cell(row.meaning)]
        else:
            values = [_code(row.options[name]) if name in row.options else "" for name in varying]
            kind = " or ".join(f"`{part}`" for part in row.type.split(" | "))
            cells = [f"`{row.key}`", kind, _code(row.default), *values, _cell(row.meaning)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _schema_name(cls: type) -> str:
    return f"`{cls.__module__}.{cls.__qualname__}`"


def reference_markdown(name: str) -> str:
    """The reference of a config group (``algo``) or of a primary config (``config``, ``eval``) as markdown."""
    if name in PRIMARY:
        table = primary_table(name)
        intro = f"`conf/{name}.yaml` ({PRIMARY[name]}), schema {_schema_name(table.schema)}:"
        return f"{intro}\n\n{render_table(table, option_label='')}\n"
    if name not in GROUP_PACKAGES:
        raise KeyError(f"no config group or primary config {name!r}; known: {[*PRIMARY, *GROUP_PACKAGES]}")
    parts = []
    for table in group_tables(name):
        options = ", ".join(f"`{name}={option}`" for option in table.options)
        parts.append(f"Schema {_schema_name(table.schema)}; options {options}:\n\n{render_table(table)}\n")
    return "\n".join(parts)
