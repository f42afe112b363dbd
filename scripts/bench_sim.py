"""Benchmark the built-in simulator: env steps per second (360-beam scan + enemy detection per step) on one core.

Usage::

    taskset -c 0 .venv/bin/python scripts/bench_sim.py [--steps 20000] [--case 1v2] [--backend sim]
    taskset -c 0 .venv/bin/python scripts/bench_sim.py --backend twin --gap strong [--gap-seed 0]

Random moves (seeded), a reset every episode; the first ``--warmup`` steps (kernel loading, first-call costs) are
not timed. The last line printed is one JSON object: ``steps_per_s`` (wall clock), ``cpu_steps_per_s`` (this
process's CPU time, which a loaded machine inflates less than the wall clock), ``step_ms`` / ``cpu_step_ms``,
and ``realtime_factor`` (simulated robot-clock seconds per wall second; the paper's Gazebo ran at 2.4).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from sim2real.core.errors import ConfigError
from sim2real.experiment.config.presets import preset
from sim2real.experiment.factory import RunSetupError, build_arena_env, build_backend_params
from sim2real.robots.sim import SimParams
from sim2real.world.arena import ArenaError


def backend_values(backend: str, gap: str | None, gap_seed: int) -> str | dict[str, Any]:
    """The backend preset ``backend``, with the gap preset ``gap`` (drawn from ``gap_seed``) when given."""
    if gap is None:
        return backend
    return {**preset("backend", backend), "gap": {**preset("gap", "none"), **preset("gap", gap), "seed": gap_seed}}


def run(*, steps: int, case: str, backend: str, gap: str | None = None, gap_seed: int = 0, seed: int = 0,
        warmup: int = 100) -> dict[str, Any]:  # fmt: skip
    """Time ``steps`` random moves; returns the JSON summary's fields.

    Raises:
        ConfigError: ``backend`` is not a simulated backend (a real robot is not benchmarked here).
    """
    values = backend_values(backend, gap, gap_seed)
    if not isinstance(build_backend_params(values), SimParams):
        raise ConfigError(f"--backend {backend} is not a simulated backend; use sim or twin (conf/backend)")
    env = build_arena_env(case=case, backend=values)
    rng = np.random.default_rng(seed)
    actions = [int(a) for a in rng.integers(0, 4, size=steps)]
    env.reset(seed=seed)
    for a in actions[:warmup]:
        env.step(a)
    robot_s = 0.0
    wall, cpu = time.perf_counter(), time.process_time()
    for i, a in enumerate(actions):
        if i % env.episode_length == 0:
            env.reset()
        robot_s += env.step(a)[4]["robot_s"]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {
        "steps_per_s": round(steps / wall, 1),
        "cpu_steps_per_s": round(steps / cpu, 1) if cpu > 0 else None,
        "step_ms": round(1000 * wall / steps, 4),
        "cpu_step_ms": round(1000 * cpu / steps, 4),
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "realtime_factor": round(robot_s / wall, 1),
        "steps": steps,
        "beams": env.lidar.beams,
        "case": case,
        "backend": backend,
        "gap": gap or "none",
        "gap_seed": gap_seed if gap else None,
    }


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="timed steps (at least 1)")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps first (at least 0)")
    parser.add_argument("--case", default="1v2", help="a case preset (conf/case)")
    parser.add_argument("--backend", default="sim", help="a simulated backend preset (conf/backend: sim, twin)")
    parser.add_argument("--gap", help="a gap preset (conf/gap) for the backend's field; default: the preset's own")
    parser.add_argument("--gap-seed", type=int, default=0, help="seed of the gap's field draw")
    parser.add_argument("--seed", type=int, default=0, help="seed of the moves and the episodes")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    if args.warmup < 0:
        parser.error(f"--warmup must be at least 0, got {args.warmup}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        result = run(steps=args.steps, case=args.case, backend=args.backend, gap=args.gap, gap_seed=args.gap_seed,
                     seed=args.seed, warmup=args.warmup)  # fmt: skip
    except (ConfigError, RunSetupError, ArenaError, ValueError) as err:
        print(f"bench_sim.py: error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
