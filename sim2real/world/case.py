"""A case of the study: where the robot starts, where the enemies stand, and how many it must see.

The paper's cases: 1v1 (one enemy, reward when N_E = 1) and 1v2 (two enemies, reward when N_E = 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim2real.core.checks import at_least, pair, require
from sim2real.core.types import Pose2D
from sim2real.world.arena import Arena, ArenaError
from sim2real.world.geometry import box_corners, convex_polygons_overlap


@dataclass
class Case:
    """Start and enemy placement, map frame. The defaults are the paper's 1v2 case (``conf/case/1v2.yaml``): the
    1v1 enemy in the blue supply zone, and one east of the centre obstacle O4.

    Attributes:
        name: label (``1v1``, ``1v2``).
        start: robot start [x, y] in metres (yaw 0); it must be a cell centre of the grid.
        enemies: one [x, y, yaw_deg] per enemy robot, metres and degrees. Enemies do not move.
        target: n, the number of visible enemies that earns reward 1; null = every enemy (``len(enemies)``: 1v1
            one, 1v2 two).
        episode_length: iterations (moves) per episode.
    """

    name: str = "1v2"
    start: list[float] = field(default_factory=lambda: [0.5, 0.5])
    enemies: list[list[float]] = field(default_factory=lambda: [[4.5, 1.0, 90.0], [5.5, 3.5, 90.0]])
    target: int | None = None
    episode_length: int = 10

    def __post_init__(self) -> None:
        pair("case.start", self.start, "[x, y] in metres", error=ArenaError)
        for i, enemy in enumerate(self.enemies):
            require(len(enemy) == 3, f"case.enemies[{i}] = {list(enemy)} must be [x, y, yaw_deg]", error=ArenaError)
        if self.target is None:
            self.target = len(self.enemies)
        require(
            0 <= self.target <= len(self.enemies),
            f"case.target = {self.target} must lie between 0 and the number of enemies ({len(self.enemies)})",
            error=ArenaError,
        )
        at_least("case.episode_length", self.episode_length, 1, error=ArenaError)

    @property
    def start_pose(self) -> Pose2D:
        return Pose2D(float(self.start[0]), float(self.start[1]), 0.0)

    def enemy_poses(self) -> list[Pose2D]:
        return [Pose2D(float(x), float(y), float(np.deg2rad(yaw))) for x, y, yaw in self.enemies]

    def enemy_boxes(self, size: tuple[float, float]) -> list[np.ndarray]:
        """Corner arrays (4, 2) of the enemy footprints, map frame."""
        return [box_corners(p.x, p.y, p.yaw, *size) for p in self.enemy_poses()]


def check_case_in_arena(case: Case, arena: Arena, enemy_size: tuple[float, float]) -> None:
    """Raise :class:`ArenaError` naming the field when the start or an enemy is off the field or in an obstacle,
    or when two enemies overlap."""
    x, y = case.start
    if not bool(arena.in_field(x, y)):
        raise ArenaError(f"case.start = {list(case.start)} lies outside the field {arena.bounds}")
    for rect in arena.obstacles:
        if bool(rect.contains(x, y)):
            raise ArenaError(f"case.start = {list(case.start)} lies inside obstacle {rect}")
    boxes = case.enemy_boxes(enemy_size)
    for i, box in enumerate(boxes):
        where = f"case.enemies[{i}] = {list(case.enemies[i])}"
        if not np.all(arena.in_field(box[:, 0], box[:, 1])):
            raise ArenaError(f"{where}: the enemy's footprint leaves the field {arena.bounds}")
        for rect in arena.obstacles:
            if convex_polygons_overlap(rect.corners(), box):
                raise ArenaError(f"{where}: the enemy overlaps obstacle {rect}")
        for j in range(i):
            if convex_polygons_overlap(boxes[j], box):
                raise ArenaError(
                    f"{where}: the enemy overlaps case.enemies[{j}] = {list(case.enemies[j])} "
                    f"({enemy_size[0]} x {enemy_size[1]} m footprints)"
                )
