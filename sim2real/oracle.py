"""The best possible episode: dynamic programming over cells x iterations on ground-truth visibility.

Visibility is computed from the noise-free simulator: an enemy counts as visible from a cell when at least
``min_points`` noise-free beams from the cell centre hit it. A move into a blocked or off-field cell leaves the
robot in place, exactly as the backends do, so "staying" against a wall is a legal way to hold a good cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim2real.backends.sim import visible_enemies, world_scene
from sim2real.sensing.lidar import LidarSpec, simulate_scan
from sim2real.sensing.scan import Pose2D
from sim2real.world.build import World
from sim2real.world.grid import MOVES, Cell, Grid


@dataclass(frozen=True)
class OracleResult:
    """Optimal episodic reward, one optimal action sequence and the cells it visits (start included)."""

    reward: float
    actions: tuple[int, ...]
    path: tuple[Cell, ...]


def visibility_map(world: World, lidar: LidarSpec, min_points: int = 3) -> np.ndarray:
    """Ground-truth visible-enemy count per cell (n_rows, n_cols); -1 on blocked cells."""
    boxes = world.case.enemy_boxes(world.enemy_size)
    scene, n_static = world_scene(world.arena, boxes)
    counts = np.full(world.grid.shape, -1, dtype=int)
    for cell in world.grid.free_cells():
        x, y = world.grid.centre(cell)
        _, hits = simulate_scan(lidar, Pose2D(x, y, 0.0), scene, rng=None)
        counts[cell] = visible_enemies(hits, n_static, len(boxes), min_points)
    return counts


def optimal_episode(grid: Grid, reward: np.ndarray, start: Cell, horizon: int) -> OracleResult:
    """Maximise the summed per-iteration reward over ``horizon`` moves from ``start``.

    Args:
        grid: the decision grid; ``grid.next_cell`` defines the moves.
        reward: (n_rows, n_cols) reward earned on arriving in (or staying in) a cell.
        start: the start cell (its own reward is not earned: reward follows a move).
        horizon: moves per episode.
    """
    cells = grid.free_cells()
    index = {c: i for i, c in enumerate(cells)}
    successor = np.array([[index[grid.next_cell(c, a)] for a in range(len(MOVES))] for c in cells])
    gain = np.array([reward[c] for c in cells], dtype=float)[successor]  # (cells, actions)
    value = np.zeros(len(cells))
    best_action = np.zeros((horizon, len(cells)), dtype=int)
    for t in reversed(range(horizon)):
        q = gain + value[successor]
        best_action[t] = np.argmax(q, axis=1)
        value = q.max(axis=1)
    position = index[start]
    actions, path = [], [start]
    for t in range(horizon):
        action = int(best_action[t, position])
        position = int(successor[position, action])
        actions.append(action)
        path.append(cells[position])
    return OracleResult(float(value[index[start]]), tuple(actions), tuple(path))


def solve_visibility(world: World, visible: np.ndarray) -> OracleResult:
    """The oracle from a :func:`visibility_map`: reward where the visible count equals the case's target."""
    reward = (visible == world.case.target).astype(float)
    start = world.grid.cell_of(*world.case.start)
    return optimal_episode(world.grid, reward, start, world.case.episode_length)


def solve_case(world: World, lidar: LidarSpec, min_points: int = 3) -> OracleResult:
    """The oracle for a world: optimal reward of one episode of ``world.case.episode_length`` moves."""
    return solve_visibility(world, visibility_map(world, lidar, min_points))
