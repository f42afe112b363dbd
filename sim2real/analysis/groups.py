"""Grouping runs into replicates: algo x case x backend x swept values (every override but the seed).

A config key counts as swept for an algorithm when it appears in some run's ``.hydra/overrides.yaml`` and takes
at least two different values over that algorithm's runs (so ``algo.episodes=50`` given to every run does not
split anything). Values are read from the resolved config, so ``algo.lr=0.001`` given explicitly and the same
learning rate as the preset default fall into one group. ``*.init_from`` (a path that differs per run) only
counts as set or not: "warm-started". The reality gap (``backend.gap.name``) and the transfer mode
(``transfer.mode``) split runs whenever they differ, however they were set (a ``gap=`` preset, or an evaluation
run of ``sim2real-eval``); their seeds and sources (``backend.gap.seed``, ``transfer.source``, ``run``) do not.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass
from typing import Any

from sim2real.analysis.runs import Run

#: Overrides that never define a group: the replicate index, names already in the group key (a task is the
#: key's case), the gap's seed and the transfer's source (see CONFIG_VARIANT_KEYS), and settings that change how
#: long or how verbosely a run goes but not what it learns (runs of different lengths are replicates).
IGNORED_KEYS = frozenset(
    {"seed", "algo.name", "case.name", "backend.name", "task", "resume", "torch_threads"}
    | {"gap", "backend.gap.seed", "transfer.source", "run"}
)
#: Config keys that join the variant whenever their value differs from the default among an algorithm's runs,
#: whether or not an override set them (key -> (default, label in plots)).
CONFIG_VARIANT_KEYS = {"backend.gap.name": ("none", "gap"), "transfer.mode": ("none", "transfer")}
IGNORED_PREFIXES = ("hydra", "train.", "eval.", "output.")
#: Config groups whose selection is part of the group key through ``cfg.<group>.name``; a preset with another
#: file name than its ``name`` (``algo=dqn_real``, name dqn) is a variant.
IDENTITY_GROUPS = ("algo", "case", "backend")
WARM_START_SUFFIX = "init_from"
WARM_START_VALUE = "warm-started"

Variant = tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class GroupKey:
    """What makes runs replicates of each other."""

    algo: str
    case: str
    backend: str
    variant: Variant = ()

    @property
    def variant_label(self) -> str:
        """``lr=0.01, warm-started``; empty for runs with no swept value."""
        return ", ".join(
            value if value == WARM_START_VALUE else f"{_label(key)}={value}" for key, value in self.variant
        )


@dataclass(frozen=True, eq=False)
class RunGroup:
    """Replicates (normally one run per seed) of one configuration."""

    key: GroupKey
    runs: tuple[Run, ...]

    @property
    def seeds(self) -> list[int]:
        return sorted(run.seed for run in self.runs)


def _label(key: str) -> str:
    return CONFIG_VARIANT_KEYS[key][1] if key in CONFIG_VARIANT_KEYS else key.rsplit(".", 1)[-1]


def override_key(override: str) -> str | None:
    """The config key an override sets (``+algo.lr=1`` -> ``algo.lr``); None for deletions and launcher keys."""
    if "=" not in override or override.startswith("~"):
        return None
    key = override.split("=", 1)[0].lstrip("+")
    return None if key.startswith(IGNORED_PREFIXES) or key in IGNORED_KEYS else key


def override_value(overrides: tuple[str, ...], key: str) -> str | None:
    """The value the last override of ``key`` set, as written."""
    values = [o.split("=", 1)[1] for o in overrides if "=" in o and o.split("=", 1)[0].lstrip("+") == key]
    return values[-1] if values else None


def variant_value(run: Run, key: str) -> str:
    """The text a swept key contributes to a run's variant ("" for none)."""
    if key in IDENTITY_GROUPS:
        selected = override_value(run.overrides, key)
        return selected if selected not in (None, getattr(run, key)) else ""
    if key in CONFIG_VARIANT_KEYS:
        value = config_value(run.config, key)
        return "" if value in (None, CONFIG_VARIANT_KEYS[key][0]) else str(value)
    return _value_text(key, config_value(run.config, key))


def config_value(config: dict[str, Any], dotted_key: str) -> Any:
    """``config['a']['b']`` for ``a.b``; a config group selection (a mapping) gives its ``name``."""
    node: Any = config
    for part in dotted_key.replace("/", ".").split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node.get("name", node) if isinstance(node, dict) else node


def _value_text(key: str, value: Any) -> str:
    if key.endswith(WARM_START_SUFFIX):
        return WARM_START_VALUE if value not in (None, "", "null") else ""
    return f"{value:g}" if isinstance(value, float) else str(value)


def assign_variants(runs: list[Run]) -> None:
    """Set ``run.variant`` for every run from the keys swept among the runs of its algorithm."""
    by_algo: dict[str, list[Run]] = defaultdict(list)
    for run in runs:
        by_algo[run.algo].append(run)
    for algo_runs in by_algo.values():
        keys = sorted(
            {k for run in algo_runs for o in run.overrides if (k := override_key(o))} | set(CONFIG_VARIANT_KEYS)
        )
        values = {key: [variant_value(run, key) for run in algo_runs] for key in keys}
        swept = [
            k
            for k in keys
            if len(set(values[k])) > 1 or (k in (*IDENTITY_GROUPS, *CONFIG_VARIANT_KEYS) and any(values[k]))
        ]
        for i, run in enumerate(algo_runs):
            run.variant = tuple((key, values[key][i]) for key in swept if values[key][i])


def group_runs(runs: list[Run]) -> list[RunGroup]:
    """Runs grouped by algo x case x backend x variant, in a stable order."""
    assign_variants(runs)
    grouped: dict[GroupKey, list[Run]] = defaultdict(list)
    for run in runs:
        grouped[GroupKey(run.algo, run.case, run.backend, run.variant)].append(run)
    order = sorted(grouped, key=lambda k: (k.case, k.backend, ALGO_ORDER.get(k.algo, 9), k.algo, k.variant))
    return [RunGroup(key, tuple(sorted(grouped[key], key=lambda r: (r.seed, str(r.path))))) for key in order]


ALGO_ORDER = {"pilco": 0, "dqn": 1, "random": 2}


def _primary_rank(group: RunGroup, usage: Counter) -> tuple[int, int, int]:
    """How strongly a group claims its algo x case x backend slot: the variant's use over the algorithm's runs,
    then runs in this group, then fewer swept values (the plain preset)."""
    return (usage[(group.key.algo, group.key.variant)], len(group.runs), -len(group.key.variant))


def _slot(group: RunGroup) -> tuple[str, str, str]:
    return (group.key.algo, group.key.case, group.key.backend)


def primary_groups(groups: list[RunGroup]) -> list[RunGroup]:
    """One group per algo x case x backend: the variant most common over the algorithm's runs.

    Ties go to the group with more runs, then to the one with fewer swept values (the plain preset), then to the
    first in order (:func:`tied_variant_notes` says so).
    """
    usage = Counter((g.key.algo, g.key.variant) for g in groups for _ in g.runs)
    best: dict[tuple[str, str, str], RunGroup] = {}
    for group in groups:
        current = best.get(_slot(group))
        if current is None or _primary_rank(group, usage) > _primary_rank(current, usage):
            best[_slot(group)] = group
    return [g for g in groups if best[_slot(g)] is g]


def tied_variant_notes(groups: list[RunGroup]) -> list[str]:
    """A note per algo x case x backend where variants tie for the figures, naming the one shown."""
    usage = Counter((g.key.algo, g.key.variant) for g in groups for _ in g.runs)
    shown = {_slot(g): g for g in primary_groups(groups)}
    notes = []
    for slot, chosen in shown.items():
        rank = _primary_rank(chosen, usage)
        tied = [g for g in groups if _slot(g) == slot and g is not chosen and _primary_rank(g, usage) == rank]
        if tied:
            others = ", ".join(g.key.variant_label or "no swept value" for g in tied)
            notes.append(
                f"{' '.join(slot)}: variants {chosen.key.variant_label or 'no swept value'} and {others} tie "
                f"({len(chosen.runs)} run(s) each); the figures show {chosen.key.variant_label or 'no swept value'}"
                " (the first in order), summary.md lists all"
            )
    return notes
