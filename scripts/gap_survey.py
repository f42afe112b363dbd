#!/usr/bin/env python
"""What a gap preset does to a case, without training: one JSON line per case x gap x field seed.

For each field (``backend.gap.seed``) of the twin with the preset: ``optimal_reward`` (noise-free optimum of the
field), ``expected_optimum`` (the best mean episodic reward under the field's noise, ``ArenaEnv.expected_optimum``)
and ``nominal_path_expected``: the expected reward of the simulator's optimal action sequence played on the field
(what a policy that learnt the simulator's optimum would earn there, navigation failures left out). The last
line per case x gap summarises the range. Use it to size a gap before a study.

Usage::

    .venv/bin/python scripts/gap_survey.py                       # cases 1v1, 1v2; gaps none, mild, strong; 7 fields
    .venv/bin/python scripts/gap_survey.py --gaps strong --fields 20 --set clutter_rate=0.5
    .venv/bin/python scripts/gap_survey.py --gaps strong --set clutter_rate=0.5 --dry-run   # check, list, stop

Bad input (an unknown case, gap or key, a value out of range, NaN) stops before anything is computed, with one
line naming it and exit status 2.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from typing import Any

import yaml

from sim2real.core.errors import ConfigError
from sim2real.envs.arena_env import ArenaEnv
from sim2real.envs.oracle import expected_reward_map
from sim2real.experiment.config.presets import preset
from sim2real.experiment.factory import build_arena_env, build_backend_params, build_world
from sim2real.robots.base import SimulatedField
from sim2real.world.arena import ArenaError

PROG = "gap_survey.py"


def nominal_path_expected(env: ArenaEnv, actions: tuple[int, ...], scans_per_cell: int = 32) -> float:
    """Summed reward probability along ``actions`` on the field of ``env`` (moves the field blocks: stays)."""
    if not isinstance(env.backend, SimulatedField):
        raise TypeError(f"the survey probes a simulated field; {type(env.backend).__name__} has none")
    probe_backend = copy.deepcopy(env.backend)
    probe_backend.reset(env.world.case.start_pose, seed=0)
    nav = env.backend.field.nav_grid

    def probe(cell):
        return env.detect(probe_backend.sense_in(cell)).count == env.target

    probability = expected_reward_map(env.world, probe, nav.free_cells(), scans_per_cell)
    cell, total = env.world.grid.cell_of(*env.world.case.start), 0.0
    for action in actions:
        cell = nav.next_cell(cell, action)
        total += float(probability[cell])
    return total


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", default="1v1,1v2")
    parser.add_argument("--gaps", default="none,mild,strong")
    parser.add_argument("--fields", type=int, default=7, help="field seeds per gap (0 .. N-1)")
    parser.add_argument("--backend", default="twin")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a gap value")
    parser.add_argument("--dry-run", action="store_true", help="check every input, list what would run, stop")
    args = parser.parse_args(argv)
    if args.fields < 1:
        parser.error(f"--fields {args.fields}: at least 1 field seed")
    if bad := [item for item in args.set if "=" not in item or not item.split("=", 1)[0]]:
        parser.error(f"--set {bad[0]!r}: expected KEY=VALUE (a key of backend.gap, e.g. clutter_rate=0.5)")
    return args


def backend_values(backend: str, gap: str, extra: dict[str, Any], seed: int) -> dict[str, Any]:
    return {**preset("backend", backend), "gap": {**preset("gap", gap), **extra, "seed": seed}}


def check(args: argparse.Namespace, extra: dict[str, Any]) -> list[tuple[str, str]]:
    """Every case and gap with the overrides, validated as a run would (raises ConfigError, ArenaError)."""
    cases, gaps = args.cases.split(","), args.gaps.split(",")
    for case in cases:
        build_world(case=case)
    for gap in gaps:
        build_backend_params(backend_values(args.backend, gap, extra, 0))
    return [(case, gap) for case in cases for gap in gaps]


def survey(args: argparse.Namespace, extra: dict[str, Any]) -> None:
    for case in args.cases.split(","):
        actions = build_arena_env(case=case).oracle.actions
        for gap in args.gaps.split(","):
            lines = []
            for seed in range(args.fields):
                env = build_arena_env(case=case, backend=backend_values(args.backend, gap, extra, seed))
                lines.append(
                    {
                        "case": case, "gap": gap, "field_seed": seed, "optimal_reward": env.oracle.reward,
                        "expected_optimum": round(env.expected_optimum().reward, 3),
                        "nominal_path_expected": round(nominal_path_expected(env, actions), 3),
                    }
                )  # fmt: skip
                print(json.dumps(lines[-1]), flush=True)
            ranges = {key: [min(x[key] for x in lines), max(x[key] for x in lines)] for key in lines[0] if "_" in key}
            ranges.pop("field_seed")
            print(json.dumps({"case": case, "gap": gap, "fields": args.fields, "range": ranges}), flush=True)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        extra = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
        planned = check(args, extra)
        if args.dry_run:
            for case, gap in planned:
                print(json.dumps({"case": case, "gap": gap, "fields": args.fields, "backend": args.backend, **extra}))
            return 0
        survey(args, extra)
    except (ConfigError, ArenaError, yaml.YAMLError) as err:
        print(f"{PROG}: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
