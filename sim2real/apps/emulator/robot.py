"""The robot behind the emulator: our simulator over the same world, driven goal by goal on a wall clock.

The simulator (:class:`~sim2real.robots.sim.SimBackend`) decides where a goal leads and how long it takes on the
robot clock; the emulator waits that long divided by ``time_scale`` and only then moves the robot, so every scan
stamped after a goal's result shows the robot where the result says it is. Poses are field-frame here; the
emulator shifts them into the map frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim2real.core.types import Pose2D, Scan
from sim2real.robots.sim import SimBackend, SimParams
from sim2real.sensing.lidar import simulate_scan
from sim2real.world.build import World


@dataclass(frozen=True)
class PlannedMove:
    """Where a goal will leave the robot and how long the move takes.

    Attributes:
        end_pose: true pose after the move, field frame.
        robot_s: robot-clock seconds of the move (planning + travel + settling).
        planning_s: robot-clock seconds of planning alone (an aborted goal takes this long).
        reached: whether the robot gets to the goal.
        message: why not.
    """

    end_pose: Pose2D
    robot_s: float
    planning_s: float
    reached: bool
    message: str


class EmulatedRobot:
    """True pose, localisation noise and LiDAR of one emulated robot among the case's enemies."""

    def __init__(self, world: World, params: SimParams, seed: int = 0, min_points: int = 3) -> None:
        boxes = world.case.enemy_boxes(world.enemy_size)
        self.world = world
        self.params = params
        self.sim = SimBackend(
            arena=world.arena, grid=world.grid, enemy_boxes=boxes, params=params, min_points=min_points
        )
        self.sim.reset(world.case.start_pose, seed=seed)
        self.rng = np.random.default_rng(seed + 1)

    @property
    def true_pose(self) -> Pose2D:
        return self.sim.true_pose

    def plan(self, goal: Pose2D) -> PlannedMove:
        """What ``goal`` (field frame) would do, without moving the robot yet."""
        here = self.sim.true_pose
        outcome = self.sim.move_to(goal)
        end = self.sim.true_pose
        self.sim.true_pose = here
        return PlannedMove(end, outcome.robot_s, self.params.planning_s, outcome.reached, outcome.message)

    def finish(self, move: PlannedMove) -> None:
        """The move is over: the robot is where the plan said."""
        self.sim.true_pose = move.end_pose

    def estimated_pose(self) -> Pose2D:
        """The robot's localisation estimate (truth + Gaussian noise), field frame."""
        p, truth = self.params, self.sim.true_pose
        ex, ey = p.localisation_noise * self.rng.standard_normal(2)
        eyaw = p.localisation_yaw_noise * self.rng.standard_normal()
        return Pose2D(truth.x + ex, truth.y + ey, truth.yaw + eyaw)

    def scan(self, stamp: float, nan_fraction: float = 0.0) -> Scan:
        """A LiDAR scan from the true pose (laser frame); ``nan_fraction`` of the beams return nothing."""
        scan, _ = simulate_scan(self.params.lidar, self.sim.true_pose, self.sim.scene, self.rng, stamp)
        if nan_fraction > 0:
            ranges = scan.ranges.copy()
            ranges[self.rng.random(ranges.shape[0]) < nan_fraction] = np.nan
            scan = Scan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max, stamp)
        return scan
