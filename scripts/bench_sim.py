"""Benchmark the built-in simulator: env steps per second (360-beam scan + enemy detection per step) on one core.

Usage: python scripts/bench_sim.py [--steps N] [--case 1v2] [--backend sim]
The last line printed is one JSON object with ``steps_per_s`` and ``realtime_factor`` (simulated robot-clock
seconds per wall second; the paper's Gazebo ran at 2.4).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sim2real.experiment.factory import build_arena_env


def run(steps: int, case: str, backend: str, seed: int = 0) -> dict[str, float]:
    env = build_arena_env(case=case, backend=backend)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 4, size=steps)
    env.reset(seed=seed)
    for a in actions[:100]:  # warm-up
        env.step(int(a))
    robot_s = 0.0
    start = time.perf_counter()
    for i, a in enumerate(actions):
        if i % env.episode_length == 0:
            env.reset()
        robot_s += env.step(int(a))[4]["robot_s"]
    elapsed = time.perf_counter() - start
    return {
        "steps_per_s": round(steps / elapsed, 1),
        "realtime_factor": round(robot_s / elapsed, 1),
        "step_ms": round(1000 * elapsed / steps, 4),
        "beams": env.lidar.beams,
        "case": case,
        "backend": backend,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--case", default="1v2")
    parser.add_argument("--backend", default="sim")
    args = parser.parse_args()
    print(json.dumps(run(args.steps, args.case, args.backend)))


if __name__ == "__main__":
    main()
