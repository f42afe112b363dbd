"""The best possible episode: dynamic programming over cells x iterations on ground-truth visibility.

Visibility is computed from the noise-free simulator: an enemy counts as visible from a cell when at least
``min_points`` noise-free beams from the cell centre hit it. A move into a blocked or off-field cell leaves the
robot in place, exactly as the backends do, so "staying" against a wall is a legal way to hold a good cell.

On a field with a reality gap (:func:`solve_field`) the reward of a cell is what the robot's own detector counts
on the noise-free scan it takes there: from where it really stops (the cell centre minus the fixed localisation
error), with the field's true LiDAR mount and range bias, seen through the nominal map and the pose it believes;
moves the field blocks leave the robot in place. With no gap this equals the visibility oracle (tested on the
packaged cases).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from sim2real.core.types import Pose2D
from sim2real.robots.gap import Field
from sim2real.sensing.detection import DetectionParams, detect_enemies
from sim2real.sensing.lidar import LidarSpec, simulate_scan
from sim2real.sensing.visibility import visible_enemies, world_scene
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


def field_detection_map(world: World, field: Field, lidar: LidarSpec, detection: DetectionParams) -> np.ndarray:
    """Enemies the detector counts per cell (n_rows, n_cols) on the noise-free scan of ``field``; -1 where the
    robot cannot stand (blocked in the nominal grid or on the field).

    Args:
        world: the nominal world (its arena is the map the detector knows).
        field: the drawn field (:func:`sim2real.robots.gap.draw_field`).
        lidar: the nominal LiDAR mount the detector assumes.
        detection: the detector's settings.
    """
    counts = np.full(world.grid.shape, -1, dtype=int)
    e = field.localisation
    for cell in field.nav_grid.free_cells():
        x, y = world.grid.centre(cell)
        truth = Pose2D(x - e.dx, y - e.dy, -e.dyaw)
        scan, _ = simulate_scan(field.lidar, truth, field.scene, rng=None)
        if field.range_bias_m:
            scan = replace(scan, ranges=scan.ranges + field.range_bias_m)
        counts[cell] = detect_enemies(scan, Pose2D(x, y, 0.0), world.arena, lidar, detection).count
    return counts


def solve_field(world: World, field: Field, lidar: LidarSpec, detection: DetectionParams) -> OracleResult:
    """The best possible episode on a field with a reality gap (see the module docstring)."""
    reward = (field_detection_map(world, field, lidar, detection) == world.case.target).astype(float)
    start = world.grid.cell_of(*world.case.start)
    return optimal_episode(field.nav_grid, reward, start, world.case.episode_length)


def field_visibility_map(world: World, field: Field, min_points: int = 3) -> np.ndarray:
    """Ground truth on a field: enemies hit by at least ``min_points`` noise-free beams of the true LiDAR from
    where the robot really stops in each cell (its centre minus the fixed localisation error), in the field's true
    scene (n_rows, n_cols); -1 where the robot cannot stand."""
    counts = np.full(world.grid.shape, -1, dtype=int)
    e = field.localisation
    for cell in field.nav_grid.free_cells():
        x, y = world.grid.centre(cell)
        _, hits = simulate_scan(field.lidar, Pose2D(x - e.dx, y - e.dy, -e.dyaw), field.scene, rng=None)
        counts[cell] = visible_enemies(hits, field.n_static, len(field.enemies), min_points)
    return counts


def solve_field_truth(world: World, field: Field, min_points: int = 3) -> OracleResult:
    """The best possible episode on a field by ground truth: a reward wherever the truly visible count equals the
    target (:func:`field_visibility_map`), the moves the field allows. With no gap: :func:`solve_case`."""
    reward = (field_visibility_map(world, field, min_points) == world.case.target).astype(float)
    start = world.grid.cell_of(*world.case.start)
    return optimal_episode(field.nav_grid, reward, start, world.case.episode_length)


def expected_reward_map(
    world: World, probe: Callable[[Cell], bool], cells: list[Cell], scans_per_cell: int
) -> np.ndarray:
    """Fraction of ``scans_per_cell`` probes per cell that earn the reward (n_rows, n_cols); 0 elsewhere.

    ``probe(cell)`` senses once in ``cell`` with every noise of the backend and returns whether the detector counted
    the case's target (:meth:`sim2real.envs.arena_env.ArenaEnv.expected_optimum` builds it).
    """
    probability = np.zeros(world.grid.shape)
    for cell in cells:
        probability[cell] = np.mean([probe(cell) for _ in range(scans_per_cell)])
    return probability


def solve_expected(world: World, grid: Grid, probability: np.ndarray) -> OracleResult:
    """The episode with the highest expected reward, per-cell reward probabilities ``probability``."""
    return optimal_episode(grid, probability, world.grid.cell_of(*world.case.start), world.case.episode_length)
