#!/usr/bin/env python
"""The best return Pendulum-v1 allows from its starts: a yardstick for Deep PILCO's Pendulum tests.

Gymnasium's Pendulum-v1 starts at an angle uniform in [-pi, pi] and an angular velocity uniform in [-1, 1] rad/s and
runs 200 steps of 0.05 s; each step costs angle^2 + 0.1 velocity^2 + 0.001 torque^2 (angle normalised to
[-pi, pi), torque in [-2, 2] N m). A learner's test return from a start is only as bad as its distance from the
best return possible from that start. This script computes that best return by finite-horizon value iteration on a
grid (angle x velocity x torque; bilinear interpolation of the value to go), then runs the greedy grid policy on
Gymnasium's own env from each start: the returns printed are *achieved* in the env, so each is a lower bound on the
true optimum from its start (the grid's value, printed beside it, approximates the optimum itself).

Usage::

    .venv/bin/python scripts/pendulum_optimum.py                       # the hardest start and 200 random ones
    .venv/bin/python scripts/pendulum_optimum.py --starts 500 --seed 1
    .venv/bin/python scripts/pendulum_optimum.py --angles 121 --velocities 61   # a coarser grid (faster)
    .venv/bin/python scripts/pendulum_optimum.py --run-seed 8                # the starts of a run's tests

``--run-seed S`` adds the best return from each start of the test episodes of ``sim2real-train task=pendulum
seed=S`` (``--train-episodes`` training episodes before them, default 20 as ``algo=pilco_control``): the runner
seeds the env at its first reset and every later reset draws from the same generator, so those starts follow from
the seed alone, in the order of the run's test rows in episodes.csv.

The last stdout line is one JSON object: ``hardest_start_return`` (hanging straight down at rest, angle pi),
``start_returns`` (their mean, min and percentiles over ``--starts`` draws of the env's own start distribution),
and the grid's sizes; with ``--run-seed``, ``run_test_starts`` and ``run_test_best_returns`` (one per test episode).
Bad arguments exit 2 with the reason.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

GRAVITY, MASS, LENGTH, DT, MAX_SPEED, MAX_TORQUE, STEPS = 10.0, 1.0, 1.0, 0.05, 8.0, 2.0, 200


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles in [-pi, pi) (rad)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def dynamics(angle: np.ndarray, speed: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Pendulum-v1 step: (next angle rad, next speed rad/s, the step's cost), as Gymnasium computes them."""
    cost = wrap(angle) ** 2 + 0.1 * speed**2 + 0.001 * torque**2
    accel = 3 * GRAVITY / (2 * LENGTH) * np.sin(angle) + 3.0 / (MASS * LENGTH**2) * torque
    next_speed = np.clip(speed + accel * DT, -MAX_SPEED, MAX_SPEED)
    return angle + next_speed * DT, next_speed, cost


class Grid:
    """Value iteration over ``STEPS`` steps on an (angle, speed) grid with ``torques`` torque levels.

    ``greedy[t]`` (angles, speeds): the index of the best torque with ``STEPS - t`` steps to go;
    ``value`` (angles, speeds): the best return over the whole episode from each grid state."""

    def __init__(self, *, angles: int, speeds: int, torques: int) -> None:
        self.angles = np.linspace(-np.pi, np.pi, angles, endpoint=False)
        self.speeds = np.linspace(-MAX_SPEED, MAX_SPEED, speeds)
        self.torques = np.linspace(-MAX_TORQUE, MAX_TORQUE, torques)
        a, s, u = np.meshgrid(self.angles, self.speeds, self.torques, indexing="ij")
        next_angle, next_speed, cost = dynamics(a, s, u)
        corners, weights = self._corners(next_angle, next_speed)
        value = np.zeros((angles, speeds))
        greedy = []
        for _ in range(STEPS):
            to_go = sum(w * value[i, j] for (i, j), w in zip(corners, weights, strict=True))
            q = -cost + to_go
            greedy.append(q.argmax(-1).astype(np.int16))
            value = q.max(-1)
        self.greedy, self.value = greedy[::-1], value

    def _fractional_index(self, angle: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(angle, speed) as fractional grid indices (the angle's in [0, angles), wrapping)."""
        fa = (wrap(angle) + np.pi) / (2 * np.pi) * len(self.angles)
        fs = (speed + MAX_SPEED) / (2 * MAX_SPEED) * (len(self.speeds) - 1)
        return fa, fs

    def _corners(self, angle: np.ndarray, speed: np.ndarray):
        """The four grid neighbours of each (angle, speed) and their bilinear weights (the angle wraps)."""
        n_a, n_s = len(self.angles), len(self.speeds)
        fa, fs = self._fractional_index(angle, speed)
        i0 = np.floor(fa).astype(int) % n_a
        wa = fa - np.floor(fa)
        j0 = np.clip(np.floor(fs).astype(int), 0, n_s - 2)
        ws = np.clip(fs - j0, 0.0, 1.0)
        i1 = (i0 + 1) % n_a
        corners = [(i0, j0), (i1, j0), (i0, j0 + 1), (i1, j0 + 1)]
        return corners, [(1 - wa) * (1 - ws), wa * (1 - ws), (1 - wa) * ws, wa * ws]

    def torque(self, t: int, angle: float, speed: float) -> float:
        """The greedy torque (N m) at step ``t`` from the nearest grid state."""
        fa, fs = self._fractional_index(np.asarray(angle), np.asarray(speed))
        i = round(float(fa)) % len(self.angles)
        j = min(max(round(float(fs)), 0), len(self.speeds) - 1)
        return float(self.torques[self.greedy[t][i, j]])

    def grid_value(self, angle: float, speed: float) -> float:
        corners, weights = self._corners(np.asarray(angle), np.asarray(speed))
        return float(sum(w * self.value[i, j] for (i, j), w in zip(corners, weights, strict=True)))


def achieved_return(grid: Grid, angle: float, speed: float, *, env: Any) -> float:
    """The greedy grid policy's return over one episode of ``env`` (Gymnasium's Pendulum-v1) from (angle, speed)."""
    env.reset(seed=0)
    env.unwrapped.state = np.array([angle, speed])
    total, t, done = 0.0, 0, False
    while not done:
        torque = grid.torque(t, angle, speed)
        _, reward, terminated, truncated, _ = env.step(np.array([torque], dtype=np.float32))
        angle, speed = (float(v) for v in env.unwrapped.state)
        total, t, done = total + float(reward), t + 1, terminated or truncated
    return total


def run_test_starts(*, seed: int, train_episodes: int, test_episodes: int) -> list[tuple[float, float]]:
    """(angle rad, speed rad/s) at the start of each test episode of a ``task=pendulum`` run with ``seed``: the
    env's resets after ``reset(seed=seed)``, the first ``train_episodes`` of them the training episodes'."""
    import gymnasium as gym

    env = gym.make("Pendulum-v1")
    env.reset(seed=seed)
    for _ in range(train_episodes):
        env.reset()
    starts = []
    for _ in range(test_episodes):
        angle, speed = (float(v) for v in env.unwrapped.state)  # type: ignore[attr-defined]
        starts.append((angle, speed))
        env.reset()
    env.close()
    return starts


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--angles", type=int, default=401, help="grid points in angle")
    parser.add_argument("--velocities", type=int, default=201, help="grid points in angular velocity")
    parser.add_argument("--torques", type=int, default=41, help="torque levels")
    parser.add_argument("--starts", type=int, default=200, help="random starts from the env's start distribution")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random starts")
    parser.add_argument("--run-seed", type=int, default=None, help="also the starts of this run seed's tests")
    parser.add_argument("--train-episodes", type=int, default=20, help="that run's training episodes")
    parser.add_argument("--test-episodes", type=int, default=10, help="that run's test episodes (eval.episodes)")
    args = parser.parse_args(argv)
    for name, least in (("angles", 8), ("velocities", 3), ("torques", 2), ("starts", 1), ("train_episodes", 1),
                        ("test_episodes", 1)):  # fmt: skip
        if getattr(args, name) < least:
            parser.error(f"--{name} must be at least {least}, got {getattr(args, name)}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    import gymnasium as gym

    grid = Grid(angles=args.angles, speeds=args.velocities, torques=args.torques)
    env = gym.make("Pendulum-v1")
    hardest = achieved_return(grid, math.pi, 0.0, env=env)
    rng = np.random.default_rng(args.seed)
    starts = np.column_stack([rng.uniform(-np.pi, np.pi, args.starts), rng.uniform(-1.0, 1.0, args.starts)])
    returns = np.array([achieved_return(grid, a, s, env=env) for a, s in starts])
    worst = int(returns.argmin())
    report: dict[str, object] = {}
    if args.run_seed is not None:
        tests = run_test_starts(
            seed=args.run_seed, train_episodes=args.train_episodes, test_episodes=args.test_episodes
        )
        report["run_test_starts"] = [[round(a, 3), round(s, 3)] for a, s in tests]
        report["run_test_best_returns"] = [round(achieved_return(grid, a, s, env=env), 1) for a, s in tests]
    env.close()
    print(
        json.dumps(
            {
                "hardest_start_return": round(hardest, 1),
                "hardest_start_grid_value": round(grid.grid_value(math.pi, 0.0), 1),
                "start_returns": {
                    "mean": round(float(returns.mean()), 1),
                    "min": round(float(returns.min()), 1),
                    "min_start": [round(float(v), 3) for v in starts[worst]],
                    "p10": round(float(np.percentile(returns, 10)), 1),
                    "median": round(float(np.median(returns)), 1),
                },
                "starts": args.starts,
                "seed": args.seed,
                "grid": {"angles": args.angles, "velocities": args.velocities, "torques": args.torques},
                **report,
            }
        )
    )


if __name__ == "__main__":
    main()
