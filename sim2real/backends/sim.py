"""The built-in simulator backend: grid navigation, localisation noise, navigation failures, simulated LiDAR.

Time model (robot clock): an iteration costs ``planning_s`` + path length / ``speed_mps`` + ``settle_s``, times a
random factor (1 + ``time_jitter`` x N(0, 1)), floored at planning + settling. A refused move (goal cell blocked
or off the field: the robot stays) costs ``refused_move_s`` times the same factor, or planning + settling when
that is null. Execution wall time is the robot clock divided by ``real_time_factor`` (the paper's Gazebo: 2.4;
the real robot: 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim2real.backends.base import MoveOutcome, Outcome
from sim2real.sensing.lidar import LidarSpec, simulate_scan
from sim2real.sensing.scan import Pose2D
from sim2real.world.arena import Arena
from sim2real.world.geometry import Boxes
from sim2real.world.grid import Grid


@dataclass
class SimParams:
    """Settings of the simulated robot (``conf/backend/sim.yaml``, ``conf/backend/twin.yaml``).

    Attributes:
        kind: ``sim`` (this simulator); selects the backend class.
        name: the preset's name (``sim``, ``twin``), written to the CSV's ``backend`` column.
        real_time_factor: robot-clock seconds per wall second.
        localisation_noise: standard deviation of the estimated position error, metres.
        localisation_yaw_noise: standard deviation of the estimated yaw error, radians.
        stop_noise: standard deviation of where the robot stops around the goal, metres.
        nav_failure_prob: chance that a feasible move fails and the robot stays (0 disables).
        planning_s: robot-clock seconds to plan a move.
        speed_mps: average speed along the path, metres per second.
        settle_s: robot-clock seconds to stop, settle and take a scan.
        time_jitter: relative standard deviation of an iteration's duration.
        refused_move_s: robot-clock seconds of a refused move (goal cell blocked or off the field); null =
            planning_s + settle_s (the planner is asked and fails, the robot settles and scans: 6 s). The real-robot
            backend refuses such goals itself and only reads fresh sensor data (about 0.1 s): set 0.1 to compare.
        lidar: the simulated LiDAR.
    """

    kind: str = "sim"
    name: str = "sim"
    real_time_factor: float = 2.4
    localisation_noise: float = 0.01
    localisation_yaw_noise: float = 0.005
    stop_noise: float = 0.01
    nav_failure_prob: float = 0.0
    planning_s: float = 2.0
    speed_mps: float = 0.25
    settle_s: float = 4.0
    time_jitter: float = 0.0
    refused_move_s: float | None = None
    lidar: LidarSpec = field(default_factory=LidarSpec)

    def __post_init__(self) -> None:
        if self.real_time_factor <= 0:
            raise ValueError(f"backend.real_time_factor = {self.real_time_factor} must be positive")
        if not 0 <= self.nav_failure_prob <= 1:
            raise ValueError(f"backend.nav_failure_prob = {self.nav_failure_prob} must lie in [0, 1]")
        if self.speed_mps <= 0:
            raise ValueError(f"backend.speed_mps = {self.speed_mps} must be positive")
        for key in (
            "localisation_noise",
            "localisation_yaw_noise",
            "stop_noise",
            "planning_s",
            "settle_s",
            "time_jitter",
        ):
            if getattr(self, key) < 0:
                raise ValueError(f"backend.{key} = {getattr(self, key)} must not be negative")
        if self.refused_move_s is not None and not self.refused_move_s >= 0:
            raise ValueError(f"backend.refused_move_s = {self.refused_move_s} must be null or not negative")


def visible_enemies(beam_hits: np.ndarray, n_static: int, n_enemies: int, min_points: int) -> int:
    """Ground truth: enemies hit by at least ``min_points`` noise-free beams (box indices after the static ones)."""
    enemy_of_beam = beam_hits[beam_hits >= n_static] - n_static
    counts = np.bincount(enemy_of_beam, minlength=n_enemies)
    return int(np.sum(counts >= min_points))


def static_scene(arena: Arena) -> Boxes:
    """The field (rays from inside it stop at the perimeter wall) and its obstacles, as boxes."""
    return Boxes.from_rects([arena.bounds, *arena.obstacles])


def world_scene(arena: Arena, enemy_boxes: list[np.ndarray]) -> tuple[Boxes, int]:
    """The ray-casting scene: static boxes first, then one box per enemy; also the number of static boxes."""
    static = static_scene(arena)
    return static + Boxes.from_corners(enemy_boxes), len(static)


class SimBackend:
    """A robot on ``grid`` among ``enemy_boxes``; a deterministic function of its seed."""

    measures_time = False

    def __init__(
        self, arena: Arena, grid: Grid, enemy_boxes: list[np.ndarray], params: SimParams, min_points: int = 3
    ) -> None:
        self.arena = arena
        self.grid = grid
        self.params = params
        self.real_time_factor = params.real_time_factor
        self.n_enemies = len(enemy_boxes)
        self.min_points = min_points
        self.scene, self._n_static = world_scene(arena, enemy_boxes)
        self.rng = np.random.default_rng()
        self.true_pose = Pose2D(0.0, 0.0, 0.0)

    def reset(self, start: Pose2D, seed: int | None = None) -> MoveOutcome:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.true_pose = start
        return self._sense(robot_s=0.0, message="", outcome="reached")

    def move_to(self, goal: Pose2D) -> MoveOutcome:
        p = self.params
        here = self.grid.cell_of(self.true_pose.x, self.true_pose.y)
        target = self.grid.cell_of(goal.x, goal.y)
        one_move = abs(here[0] - target[0]) + abs(here[1] - target[1]) == 1
        path = [here, target] if one_move and self.grid.is_free(target) else self.grid.shortest_path(here, target)
        if path is None:
            outcome: Outcome = "off_field" if not self.grid.in_grid(target) else "blocked"
            why = "outside the field" if outcome == "off_field" else "blocked"
            return self._sense(self._refused_duration(), f"goal cell {target} is {why}; the robot stays", outcome)
        length = (len(path) - 1) * self.grid.cell_size
        if length > 0 and p.nav_failure_prob > 0 and self.rng.random() < p.nav_failure_prob:
            self.true_pose = self._stop_near(here)
            why = "navigation failed; the robot is back in its cell"
            return self._sense(self._duration(0.5 * length), why, "nav_failed")
        self.true_pose = self._stop_near(target, goal.yaw)
        return self._sense(self._duration(length), "", "reached")

    def close(self) -> None:
        pass

    def _stop_near(self, cell: tuple[int, int], yaw: float = 0.0) -> Pose2D:
        x, y = self.grid.centre(cell)
        dx, dy = self.params.stop_noise * self.rng.standard_normal(2)
        return Pose2D(x + dx, y + dy, yaw)

    def _duration(self, length: float) -> float:
        p = self.params
        base = p.planning_s + length / p.speed_mps + p.settle_s
        factor = 1.0 + p.time_jitter * self.rng.standard_normal() if p.time_jitter > 0 else 1.0
        return float(max(p.planning_s + p.settle_s, base * factor))

    def _refused_duration(self) -> float:
        """Robot-clock seconds of a refused move: ``refused_move_s`` (null: planning + settling) times the jitter."""
        p = self.params
        if p.refused_move_s is None:
            return self._duration(0.0)
        factor = 1.0 + p.time_jitter * self.rng.standard_normal() if p.time_jitter > 0 else 1.0  # same draws
        return float(max(0.0, p.refused_move_s * factor))

    def _sense(self, robot_s: float, message: str, outcome: Outcome) -> MoveOutcome:
        p = self.params
        scan, hits = simulate_scan(p.lidar, self.true_pose, self.scene, self.rng)
        ex, ey = p.localisation_noise * self.rng.standard_normal(2)
        eyaw = p.localisation_yaw_noise * self.rng.standard_normal()
        truth = self.true_pose
        estimate = Pose2D(truth.x + ex, truth.y + ey, truth.yaw + eyaw)
        visible = visible_enemies(hits, self._n_static, self.n_enemies, self.min_points)
        return MoveOutcome(scan, estimate, robot_s, outcome == "reached", message, truth, visible, outcome)
