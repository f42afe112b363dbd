"""The simulator's sensing as it was before its step was compiled: the reference the fast code must equal.

These are the old vectorised-numpy functions, kept verbatim (only their names' module changed) so the tests can
compare the compiled kernels against them beam for beam and detection for detection, on any scene and any gap
preset, including presets added after the golden files were recorded.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sim2real.core.types import Pose2D, Scan
from sim2real.robots.gap import Field
from sim2real.sensing.detection import Detection, DetectionParams
from sim2real.sensing.lidar import LidarSpec
from sim2real.world.arena import Arena
from sim2real.world.geometry import Boxes


def cast_rays(
    origin: tuple[float, float], angles: np.ndarray, boxes: Boxes, max_range: float
) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the nearest box surface along each ray (slab method in each box's frame).

    Args:
        origin: ray start (x, y), metres.
        angles: (n,) ray directions in the frame of the boxes, radians.
        boxes: the scene.
        max_range: rays hitting nothing nearer report inf.

    Returns:
        (n,) distances in metres (inf: no hit within max_range) and (n,) index of the box hit (-1: none).
    """
    cos, sin = np.cos(boxes.yaw), np.sin(boxes.yaw)
    rel_x, rel_y = origin[0] - boxes.centre[:, 0], origin[1] - boxes.centre[:, 1]
    local_x, local_y = cos * rel_x + sin * rel_y, cos * rel_y - sin * rel_x  # ray origin in each box's frame
    ca, sa = np.cos(angles)[:, None], np.sin(angles)[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # over=: a later, value-neutral change
        inv_x = 1.0 / (ca * cos + sa * sin)
        inv_y = 1.0 / (sa * cos - ca * sin)
        tx1, tx2 = (-boxes.half[:, 0] - local_x) * inv_x, (boxes.half[:, 0] - local_x) * inv_x
        ty1, ty2 = (-boxes.half[:, 1] - local_y) * inv_y, (boxes.half[:, 1] - local_y) * inv_y
    near = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    far = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    t = np.where(near > 0, near, far)  # from inside a box (the field): where the ray leaves it
    t[(far < near) | (far <= 0) | (t > max_range) | np.isnan(t)] = np.inf
    index = np.argmin(t, axis=1)
    distance = t[np.arange(t.shape[0]), index]
    return distance, np.where(np.isfinite(distance), index, -1)


def simulate_scan(
    spec: LidarSpec,
    robot: Pose2D,
    scene: Boxes,
    rng: np.random.Generator | None,
    stamp: float = 0.0,
) -> tuple[Scan, np.ndarray]:
    """A scan from a robot at ``robot`` (true pose, map frame) in ``scene``.

    Noise (``range_noise``, ``dropout``) is drawn from ``rng``; ``rng=None`` gives the noise-free scan.
    Returns the scan and, per beam, the index of the box the noise-free beam hit (-1: none).
    """
    laser = spec.laser_pose(robot)
    local = spec.angle_min + spec.angle_increment * np.arange(spec.beams)
    distance, index = cast_rays((laser.x, laser.y), local + laser.yaw, scene, spec.range_max)
    ranges = distance.copy()
    if rng is not None:
        if spec.range_noise > 0:
            ranges = ranges * (1.0 + spec.range_noise * rng.standard_normal(spec.beams))
        if spec.dropout > 0:
            ranges[rng.random(spec.beams) < spec.dropout] = np.nan
    ranges[~np.isfinite(ranges) | (ranges < spec.range_min) | (ranges > spec.range_max)] = np.nan
    scan = Scan(ranges, spec.angle_min, spec.angle_increment, spec.range_min, spec.range_max, stamp)
    return scan, index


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


def visible_enemies(beam_hits: np.ndarray, n_static: int, n_enemies: int, min_points: int) -> int:
    """Ground truth: enemies hit by at least ``min_points`` noise-free beams (box indices after the static ones)."""
    enemy_of_beam = beam_hits[beam_hits >= n_static] - n_static
    counts = np.bincount(enemy_of_beam, minlength=n_enemies)
    return int(np.sum(counts >= min_points))


def field_scan(scan: Scan, field: Field, rng: np.random.Generator) -> Scan:
    """The true scan of ``field``: range bias, extra noise and dropout, clutter blobs. No draws when all are zero.

    Args:
        scan: the simulated scan (true LiDAR in the true scene; NaN = no return).
        field: the drawn field.
        rng: the episode's gap generator.
    """
    p = field.params
    if not (field.range_bias_m or p.range_noise or p.dropout or p.clutter_rate):
        return scan
    ranges = scan.ranges.copy()
    n = ranges.shape[0]
    if p.clutter_rate:
        ranges = add_clutter(ranges, scan.range_min, p.clutter_rate, p.clutter_beams, rng)
    if p.range_noise:
        ranges = ranges * (1.0 + p.range_noise * rng.standard_normal(n))
    if p.dropout:
        ranges[rng.random(n) < p.dropout] = np.nan
    ranges = ranges + field.range_bias_m
    with np.errstate(invalid="ignore"):
        ranges[~np.isfinite(ranges) | (ranges < scan.range_min) | (ranges > scan.range_max)] = np.nan
    return dataclasses.replace(scan, ranges=ranges)


def add_clutter(ranges: np.ndarray, range_min: float, rate: float, beams: int, rng: np.random.Generator) -> np.ndarray:
    """Poisson(``rate``) blobs, each ``beams`` consecutive beams returning from one random distance in front of
    the nearest true surface among them (at least 0.3 m beyond ``range_min``). Ranges in metres, NaN = none."""
    out = ranges.copy()
    n = out.shape[0]
    for _ in range(int(rng.poisson(rate))):
        first = int(rng.integers(n))
        index = (first + np.arange(beams)) % n
        behind = np.nanmin(np.where(np.isfinite(out[index]), out[index], 12.0))
        near = range_min + 0.3
        if behind - 0.2 > near:
            out[index] = rng.uniform(near, behind - 0.2)
    return out
