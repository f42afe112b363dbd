"""Simulated 2-D LiDAR: vectorised ray casting against oriented boxes (the field, obstacles, enemy robots)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim2real.core.checks import at_least, non_negative, require, within
from sim2real.core.types import Pose2D, Scan
from sim2real.world.geometry import Boxes


@dataclass
class LidarSpec:
    """A planar LiDAR and its mounting on the robot. Defaults follow the RPLIDAR A2 and RoboRTS.

    Attributes:
        beams: number of beams per scan.
        fov_deg: field of view, degrees, centred on the laser's +x axis (360 = full turn).
        range_min: smallest valid range, metres.
        range_max: largest valid range, metres (A2M8: 12 m).
        range_noise: standard deviation of the range error as a fraction of distance (A1/A2: under 1 %).
        dropout: probability that a beam returns nothing.
        mount_x: laser position ahead of the robot centre, metres (robot frame).
        mount_y: laser position left of the robot centre, metres (robot frame).
        mount_yaw: laser yaw relative to the robot, radians (RoboRTS mounts it at 1.57).
    """

    beams: int = 360
    fov_deg: float = 360.0
    range_min: float = 0.15
    range_max: float = 12.0
    range_noise: float = 0.01
    dropout: float = 0.0
    mount_x: float = 0.15
    mount_y: float = 0.0
    mount_yaw: float = 1.5707963267948966

    def __post_init__(self) -> None:
        at_least("backend.lidar.beams", self.beams, 3)
        within("backend.lidar.fov_deg", self.fov_deg, 0.0, 360.0, open_low=True)
        non_negative("backend.lidar.range_min", self.range_min)
        require(
            self.range_max > self.range_min,
            f"backend.lidar.range_max = {self.range_max} must exceed range_min = {self.range_min}",
        )
        non_negative("backend.lidar.range_noise", self.range_noise)
        within("backend.lidar.dropout", self.dropout, 0.0, 1.0, open_high=True)

    @property
    def angle_increment(self) -> float:
        fov = np.deg2rad(self.fov_deg)
        return float(fov / self.beams if self.fov_deg >= 360 else fov / (self.beams - 1))

    @property
    def angle_min(self) -> float:
        return float(-np.pi if self.fov_deg >= 360 else -0.5 * np.deg2rad(self.fov_deg))

    def laser_pose(self, robot: Pose2D) -> Pose2D:
        """Map-frame pose of the laser for a robot at ``robot``."""
        c, s = np.cos(robot.yaw), np.sin(robot.yaw)
        return Pose2D(
            robot.x + c * self.mount_x - s * self.mount_y,
            robot.y + s * self.mount_x + c * self.mount_y,
            robot.yaw + self.mount_yaw,
        )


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
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # parallel rays: inf slabs, handled below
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
