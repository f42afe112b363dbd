"""The built-in simulator backend: grid navigation, localisation noise, navigation failures, simulated LiDAR.

Time model (robot clock): an iteration costs ``planning_s`` + path length / ``speed_mps`` + ``settle_s``, times a
random factor (1 + ``time_jitter`` x N(0, 1)), floored at planning + settling. A refused move (goal cell blocked
or off the field: the robot stays) costs ``refused_move_s`` times the same factor, or planning + settling when
that is null. Execution wall time is the robot clock divided by ``real_time_factor`` (the paper's Gazebo: 2.4;
the real robot: 1).

Reality gap (``params.gap``, :mod:`sim2real.robots.gap`): the robot drives, scans and is localised on a field
drawn once from the gap's seed; the grid it is given and the detector keep the nominal arena. With no gap the
field is the nominal world and the rows are those of the plain simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim2real.core.checks import non_negative, positive, within
from sim2real.core.types import Pose2D
from sim2real.robots.base import MoveOutcome, Outcome
from sim2real.robots.gap import draw_field
from sim2real.robots.gap_effects import fails_on_field, move_seconds, sense_field, step_drift
from sim2real.robots.gap_params import GapParams
from sim2real.sensing.lidar import LidarSpec
from sim2real.sensing.visibility import visible_enemies
from sim2real.world.arena import Arena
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
        gap: the reality gap between the nominal arena and the field this robot drives on (none by default).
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
    gap: GapParams = field(default_factory=GapParams)

    def __post_init__(self) -> None:
        positive("backend.real_time_factor", self.real_time_factor)
        within("backend.nav_failure_prob", self.nav_failure_prob, 0.0, 1.0)
        positive("backend.speed_mps", self.speed_mps)
        for key in ("localisation_noise", "localisation_yaw_noise", "stop_noise", "planning_s", "settle_s"):
            non_negative(f"backend.{key}", getattr(self, key))
        non_negative("backend.time_jitter", self.time_jitter)
        non_negative("backend.refused_move_s", self.refused_move_s, optional=True)


#: Second entropy word of the per-episode generator of the gap's per-scan and per-move draws.
_GAP_STREAM = 0x6A9


class SimBackend:
    """A robot on ``grid`` among ``enemy_boxes``, on the field of ``params.gap``; a deterministic function of its
    seed (and the gap's seed). ``start_xy``: the case's start, which the gap's extra boxes keep clear of."""

    measures_time = False

    def __init__(
        self,
        *,
        arena: Arena,
        grid: Grid,
        enemy_boxes: list[np.ndarray],
        params: SimParams,
        min_points: int = 3,
        start_xy: tuple[float, float] | None = None,
    ) -> None:
        self.arena = arena
        self.grid = grid
        self.params = params
        self.real_time_factor = params.real_time_factor
        self.n_enemies = len(enemy_boxes)
        self.min_points = min_points
        self.field = draw_field(
            params=params.gap,
            arena=arena,
            grid=grid,
            enemy_boxes=enemy_boxes,
            lidar=params.lidar,
            start_xy=start_xy or grid.centre(grid.free_cells()[0]),
        )
        self.scene, self._n_static = self.field.scene, self.field.n_static
        self.rng = np.random.default_rng()
        self.gap_rng = np.random.default_rng()
        self._drift = np.zeros(2)
        self.true_pose = Pose2D(0.0, 0.0, 0.0)

    def reset(self, start: Pose2D, seed: int | None = None) -> MoveOutcome:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
            self.gap_rng = np.random.default_rng([seed, _GAP_STREAM])
        self._drift = np.zeros(2)  # re-localised at the start
        ex, ey, eyaw = self._error()
        self.true_pose = start if not (ex or ey or eyaw) else Pose2D(start.x - ex, start.y - ey, start.yaw - eyaw)
        return self._sense(robot_s=0.0, message="", outcome="reached")

    def move_to(self, goal: Pose2D) -> MoveOutcome:
        p = self.params
        ex, ey, _ = self._error()
        here = self.grid.cell_of(self.true_pose.x + ex, self.true_pose.y + ey)  # the cell it was driven to
        target = self.grid.cell_of(goal.x, goal.y)
        one_move = abs(here[0] - target[0]) + abs(here[1] - target[1]) == 1
        path = [here, target] if one_move and self.grid.is_free(target) else self.grid.shortest_path(here, target)
        if path is None:
            outcome: Outcome = "off_field" if not self.grid.in_grid(target) else "blocked"
            why = "outside the field" if outcome == "off_field" else "blocked"
            return self._sense(self._refused_duration(), f"goal cell {target} is {why}; the robot stays", outcome)
        length = (len(path) - 1) * self.grid.cell_size
        on_field = self._field_path(here, target, path)
        if on_field is None:
            self.true_pose = self._stop_near(here)
            why = f"navigation failed: the way to cell {target} is blocked on the field; the robot is back in its cell"
            return self._sense(self._duration(0.5 * length), why, "nav_failed")
        if length > 0 and (
            (p.nav_failure_prob > 0 and self.rng.random() < p.nav_failure_prob)
            or fails_on_field(self.field, self.gap_rng)
        ):
            self.true_pose = self._stop_near(here)
            why = "navigation failed; the robot is back in its cell"
            return self._sense(self._duration(0.5 * length), why, "nav_failed")
        self.true_pose = self._stop_near(target, goal.yaw)
        return self._sense(self._duration((len(on_field) - 1) * self.grid.cell_size), "", "reached")

    def close(self) -> None:
        pass

    def sense_in(self, cell: tuple[int, int]) -> MoveOutcome:
        """Put the robot where a move to ``cell`` would stop it (noise and one move's localisation drift
        included) and sense, without any time or navigation: the oracle's Monte Carlo probe of what the detector
        sees there. Probes are independent: the drift restarts at zero for each."""
        self._drift = np.zeros(2)
        self.true_pose = self._stop_near(cell)
        outcome = self._sense(0.0, "", "reached")
        self._drift = np.zeros(2)
        return outcome

    def _error(self) -> tuple[float, float, float]:
        """The localisation error now (estimate minus truth): the field's fixed bias plus this episode's drift."""
        e = self.field.localisation
        return e.dx + float(self._drift[0]), e.dy + float(self._drift[1]), e.dyaw

    def _field_path(self, here: tuple[int, int], target: tuple[int, int], path: list) -> list | None:
        """The path the robot really drives on the field (``path`` when the field agrees); None when it is blocked."""
        nav = self.field.nav_grid
        if all(nav.is_free(cell) for cell in path):
            return path
        return nav.shortest_path(here, target)

    def _stop_near(self, cell: tuple[int, int], yaw: float = 0.0) -> Pose2D:
        """Where the robot really stops when sent to ``cell``: its centre minus the localisation error, plus noise."""
        x, y = self.grid.centre(cell)
        dx, dy = self.params.stop_noise * self.rng.standard_normal(2)
        self._drift = step_drift(self.field, self._drift, self.gap_rng)
        ex, ey, eyaw = self._error()
        return Pose2D(x + dx - ex, y + dy - ey, yaw - eyaw)

    def _duration(self, length: float) -> float:
        p = self.params
        travel = move_seconds(
            planning_s=p.planning_s, travel_s=length / p.speed_mps, field=self.field, rng=self.gap_rng
        )
        base = travel + p.settle_s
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
        scan, hits = sense_field(self.field, self.true_pose, self.rng, self.gap_rng)
        ex, ey = p.localisation_noise * self.rng.standard_normal(2)
        eyaw = p.localisation_yaw_noise * self.rng.standard_normal()
        bx, by, byaw = self._error()
        truth = self.true_pose
        estimate = Pose2D(truth.x + bx + ex, truth.y + by + ey, truth.yaw + byaw + eyaw)
        visible = visible_enemies(hits, self._n_static, self.n_enemies, self.min_points)
        return MoveOutcome(scan, estimate, robot_s, outcome == "reached", message, truth, visible, outcome)
