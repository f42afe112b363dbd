"""LiDAR-based enemy detection, the paper's algorithm (section III-E).

Scan points go to the map frame through the robot's *estimated* pose; neighbouring points are grouped where
their gap is small; each group becomes a circle (obstacle_detector's rule: radius 0.577 x the group's chord; the
centre behind the chord, away from the sensor, by an object's half depth less the group's bulge). The radius is
at least the group's reach (its farthest point from the chord's midpoint): a face or a corner of a box reaches
half its chord, but a group that runs around the robot (the room seen without a gap, or with one) has a short
chord and would otherwise be taken for a small enemy. Circles whose
centre lies outside the field, inside a known obstacle or wall grown by a margin, or that are too large, are
known structure. What remains are enemies. The function takes a plain scan and pose, never simulator internals,
so real scans go through the same code. The work is one compiled kernel (:mod:`sim2real.sensing.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from sim2real.core.checks import at_least, non_negative
from sim2real.core.types import Pose2D, Scan
from sim2real.sensing.kernels import compiled
from sim2real.sensing.lidar import LidarSpec, beam_angles
from sim2real.world.arena import Arena
from sim2real.world.geometry import Rect


@dataclass
class DetectionParams:
    """Settings of :func:`detect_enemies`.

    Attributes:
        min_points: smallest group of points that counts as an object.
        gap_base: neighbouring points closer than gap_base + gap_factor x (range x angle increment) join a group,
            metres.
        gap_factor: distance-proportional part of the gap, in multiples of the expected point spacing.
        radius_factor: circle radius as a multiple of the group's chord (0.577 in obstacle_detector).
        half_depth: how far behind a flat face the centre of an object lies, metres (an enemy box: 0.225-0.30);
            behind a corner seen from outside (two faces) the centre lies on the chord.
        max_radius: circles larger than this are walls, metres (an enemy face gives 0.35, its diagonal 0.43);
            inf keeps circles of any size.
        obstacle_margin: known obstacles are grown by this before the inside test, metres.
        wall_margin: centres closer than this to the perimeter wall are the wall, metres.
        merge_distance: circles whose centres are closer than this are one enemy, metres.
    """

    min_points: int = 3
    gap_base: float = 0.10
    gap_factor: float = 3.0
    radius_factor: float = 0.577
    half_depth: float = 0.26
    max_radius: float = field(default=0.55, metadata={"allow_inf": True})  # may be inf (config.presets.ALLOW_INF)
    obstacle_margin: float = 0.15
    wall_margin: float = 0.15
    merge_distance: float = 0.45

    def __post_init__(self) -> None:
        for key in ("gap_base", "gap_factor", "radius_factor", "max_radius", "obstacle_margin", "wall_margin"):
            non_negative(f"detection.{key}", getattr(self, key))
        at_least("detection.min_points", self.min_points, 2)


@dataclass(frozen=True)
class Detection:
    """Enemies found in one scan: centres (k, 2) in the map frame (metres) and circle radii (k,)."""

    positions: np.ndarray
    radii: np.ndarray

    @property
    def count(self) -> int:
        """N_E, the number of enemies detected."""
        return int(self.positions.shape[0])


@lru_cache(maxsize=64)
def _inner_field(bounds: Rect, margin: float) -> Rect:
    """``bounds`` shrunk by ``margin`` metres (the field less the wall margin), computed once per arena."""
    return bounds.inflated(-margin) if margin > 0 else bounds


def detection_settings(scan: Scan, laser: Pose2D, arena: Arena, params: DetectionParams) -> np.ndarray:
    """The detect kernel's settings (:data:`sim2real.sensing.kernels.DETECT_SETTINGS`) for one scan."""
    field = _inner_field(arena.bounds, params.wall_margin)
    wraps = abs(scan.angle_increment * scan.ranges.shape[0] - 2 * np.pi) < 1e-6
    return np.array(
        [
            laser.x, laser.y, scan.range_min, scan.range_max, scan.angle_increment, float(wraps),
            params.min_points, params.gap_base, params.gap_factor, params.radius_factor, params.half_depth,
            params.max_radius, field.x_min, field.y_min, field.x_max, field.y_max, params.obstacle_margin,
            params.merge_distance,
        ],
        dtype=float,
    )  # fmt: skip


def detect_enemies(
    scan: Scan, pose: Pose2D, arena: Arena, lidar: LidarSpec, params: DetectionParams | None = None
) -> Detection:
    """Find the enemies in ``scan`` taken by a robot believed to be at ``pose`` (map frame).

    Args:
        scan: the laser scan (laser frame; NaN/inf ranges are no return).
        pose: the robot's estimated pose, map frame.
        arena: the known field; its walls and obstacles are not enemies.
        lidar: where the laser sits on the robot.
        params: detection settings.
    """
    params = params or DetectionParams()
    ranges = np.ascontiguousarray(scan.ranges, dtype=float)
    n = ranges.shape[0]
    laser = lidar.laser_pose(pose)
    angles = beam_angles(scan.angle_min, scan.angle_increment, n) + laser.yaw
    settings = detection_settings(scan, laser, arena, params)
    work, index_work = np.empty((9, n)), np.empty((5, n), dtype=np.int64)
    with np.errstate(invalid="ignore"):  # NaN ranges compared
        count = int(
            compiled().detect(ranges, np.cos(angles), np.sin(angles), settings, arena.rect_array, work, index_work)
        )
    return Detection(work[7, : 2 * count].reshape(count, 2), work[8, :count])  # views of this call's own buffer
