"""LiDAR-based enemy detection, the paper's algorithm (section III-E).

Scan points go to the map frame through the robot's *estimated* pose; neighbouring points are grouped where
their gap is small; each group becomes a circle (obstacle_detector's rule: radius 0.577 x the group's chord; the
centre behind the chord, away from the sensor, by an object's half depth less the group's bulge). The radius is
at least the group's reach (its farthest point from the chord's midpoint): a face or a corner of a box reaches
half its chord, but a group that runs around the robot (the room seen without a gap, or with one) has a short
chord and would otherwise be taken for a small enemy. Circles whose
centre lies outside the field, inside a known obstacle or wall grown by a margin, or that are too large, are
known structure. What remains are enemies. The function takes a plain scan and pose, never simulator internals,
so real scans go through the same code.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim2real.core.checks import at_least, non_negative
from sim2real.core.types import Pose2D, Scan
from sim2real.sensing.lidar import LidarSpec
from sim2real.world.arena import Arena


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


def scan_to_map(scan: Scan, pose: Pose2D, lidar: LidarSpec) -> tuple[np.ndarray, np.ndarray]:
    """Valid scan points in the map frame (k, 2) and their ranges (k,), in beam order."""
    valid = scan.valid()
    laser = lidar.laser_pose(pose)
    angles = scan.angles()[valid] + laser.yaw
    ranges = scan.ranges[valid]
    points = np.stack([laser.x + ranges * np.cos(angles), laser.y + ranges * np.sin(angles)], axis=1)
    return points, ranges


def _group_ends(points: np.ndarray, ranges: np.ndarray, increment: float, params: DetectionParams, wraps: bool):
    """Split points (beam order) where neighbours are far apart.

    Returns the points rotated so that no group crosses the scan's seam, and the index of each group's last point.
    """
    following = np.concatenate([points[1:], points[:1]])
    gaps = np.hypot(following[:, 0] - points[:, 0], following[:, 1] - points[:, 1])
    spacing = np.minimum(ranges, np.concatenate([ranges[1:], ranges[:1]])) * abs(increment)
    breaks = gaps > params.gap_base + params.gap_factor * spacing
    if not wraps:
        breaks[-1] = True
    if not breaks.any():  # one closed ring of points (a robot boxed in): one group
        breaks[-1] = True
    shift = (int(np.flatnonzero(breaks)[-1]) + 1) % points.shape[0]
    if shift:
        points = np.concatenate([points[shift:], points[:shift]])
        breaks = np.concatenate([breaks[shift:], breaks[:shift]])
    return points, np.flatnonzero(breaks)


def fit_circles(
    points: np.ndarray, ranges: np.ndarray, sensor: tuple[float, float], scan: Scan, params: DetectionParams
) -> tuple[np.ndarray, np.ndarray]:
    """Group points by neighbour gap and turn each group into a circle; returns centres (k, 2) and radii (k,)."""
    if points.shape[0] < params.min_points:
        return np.empty((0, 2)), np.empty(0)
    wraps = abs(scan.angle_increment * scan.ranges.shape[0] - 2 * np.pi) < 1e-6
    points, ends = _group_ends(points, ranges, scan.angle_increment, params, wraps)
    starts = np.concatenate([[0], ends[:-1] + 1])
    sizes = ends - starts + 1
    first, last = points[starts], points[ends]
    centroids = np.add.reduceat(points, starts, axis=0) / sizes[:, None]
    chord = last - first
    # The chord's normal on the side away from the sensor.
    normal = np.stack([-chord[:, 1], chord[:, 0]], axis=1)
    normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), 1e-9)[:, None]
    normal *= np.where(np.sum(normal * (centroids - np.asarray(sensor)), axis=1) < 0, -1.0, 1.0)[:, None]
    # Sagitta: how far the group bulges toward the sensor (an L-shaped box corner bulges, a flat face does not).
    group = np.repeat(np.arange(starts.size), sizes)
    bulge = -np.sum((points - first[group]) * normal[group], axis=1)
    sagitta = np.maximum(np.maximum.reduceat(bulge, starts), 0.0)
    depth = np.maximum(params.half_depth - sagitta, 0.0)
    middle = 0.5 * (first + last)
    centres = middle + depth[:, None] * normal
    reach = np.maximum.reduceat(np.hypot(*(points - middle[group]).T), starts)
    radii = np.maximum(params.radius_factor * np.hypot(chord[:, 0], chord[:, 1]), reach)
    keep = sizes >= params.min_points
    return centres[keep], radii[keep]


def _merge_close(centres: np.ndarray, radii: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    merged_c: list[np.ndarray] = []
    merged_r: list[float] = []
    for centre, radius in zip(centres, radii, strict=True):
        for i, other in enumerate(merged_c):
            if np.linalg.norm(centre - other) < distance:
                merged_c[i] = 0.5 * (other + centre)
                merged_r[i] = max(merged_r[i], float(radius))
                break
        else:
            merged_c.append(centre)
            merged_r.append(float(radius))
    return np.array(merged_c).reshape(-1, 2), np.array(merged_r)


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
    points, ranges = scan_to_map(scan, pose, lidar)
    laser = lidar.laser_pose(pose)
    centres, radii = fit_circles(points, ranges, (laser.x, laser.y), scan, params)
    if centres.shape[0]:
        keep = radii <= params.max_radius
        keep &= arena.in_field(centres[:, 0], centres[:, 1], margin=params.wall_margin)
        keep &= ~arena.in_obstacle(centres[:, 0], centres[:, 1], margin=params.obstacle_margin)
        centres, radii = _merge_close(centres[keep], radii[keep], params.merge_distance)
    return Detection(centres, radii)
