"""Simulated 2-D LiDAR: ray casting against oriented boxes (the field, obstacles, enemy robots).

The casting and the noise run in compiled kernels (:mod:`sim2real.sensing.kernels`) on per-scene geometry computed
once (:attr:`sim2real.world.geometry.Boxes.ray_table`) and per-LiDAR beam angles computed once (:func:`beam_angles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim2real.core.checks import at_least, non_negative, require, within
from sim2real.core.types import Pose2D, Scan
from sim2real.sensing.kernels import compiled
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
        return _beam_layout(self.fov_deg, self.beams)[1]

    @property
    def angle_min(self) -> float:
        return _beam_layout(self.fov_deg, self.beams)[0]

    def laser_pose(self, robot: Pose2D) -> Pose2D:
        """Map-frame pose of the laser for a robot at ``robot``."""
        c, s = math.cos(robot.yaw), math.sin(robot.yaw)
        return Pose2D(
            robot.x + c * self.mount_x - s * self.mount_y,
            robot.y + s * self.mount_x + c * self.mount_y,
            robot.yaw + self.mount_yaw,
        )


@lru_cache(maxsize=64)
def _beam_layout(fov_deg: float, beams: int) -> tuple[float, float]:
    """(angle_min, angle_increment) in radians of ``beams`` beams over ``fov_deg`` degrees (360: a full turn)."""
    fov = np.deg2rad(fov_deg)
    increment = float(fov / beams if fov_deg >= 360 else fov / (beams - 1))
    return float(-np.pi if fov_deg >= 360 else -0.5 * np.deg2rad(fov_deg)), increment


@lru_cache(maxsize=64)
def beam_angles(angle_min: float, angle_increment: float, beams: int) -> np.ndarray:
    """(beams,) beam angles in the laser frame, radians: ``angle_min + angle_increment * i`` (read-only, cached)."""
    angles = angle_min + angle_increment * np.arange(beams)
    angles.setflags(write=False)
    return angles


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
    angles = np.asarray(angles, dtype=float)
    settings = np.array([origin[0], origin[1], max_range, *[0.0] * 9])
    zeros = _zeros(angles.shape[0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # rays parallel to a box side: inf slabs
        distance, index = compiled().scan(
            np.cos(angles), np.sin(angles), boxes.ray_table, settings, zeros, zeros, zeros, zeros
        )
    return distance, index


_NO_DRAWS: dict[int, np.ndarray] = {}


def _zeros(n: int) -> np.ndarray:
    """A read-only (n,) array of zeros: the draws of a noise that is off."""
    zeros = _NO_DRAWS.get(n)
    if zeros is None:
        zeros = _NO_DRAWS.setdefault(n, np.zeros(n))
        zeros.setflags(write=False)
    return zeros


def perturb_ranges(
    ranges: np.ndarray,
    *,
    z: np.ndarray | None,
    u: np.ndarray | None,
    noise: float,
    dropout: float,
    bias: float,
    range_min: float,
    range_max: float,
) -> np.ndarray:
    """``ranges x (1 + noise x z)`` (when noise != 0), NaN where ``u < dropout``, plus ``bias``; then NaN where not
    finite or outside [range_min, range_max]. ranges, bias, range_min, range_max in metres; z, u (n,) draws (None:
    that noise is off, nothing drawn)."""
    n = ranges.shape[0]
    settings = np.array([noise, dropout, bias, range_min, range_max], dtype=float)
    with np.errstate(invalid="ignore"):  # NaN ranges compared
        return compiled().perturb(ranges, _zeros(n) if z is None else z, _zeros(n) if u is None else u, settings)


@dataclass(frozen=True)
class ExtraNoise:
    """A second per-scan noise after the LiDAR's own (a reality gap's), in the same steps: ``ranges x (1 + noise x
    z)``, NaN where ``u < dropout``, plus ``bias`` (m), then NaN outside the LiDAR's range. z, u: (beams,) draws, None
    where that part is off (nothing was drawn)."""

    z: np.ndarray | None
    u: np.ndarray | None
    noise: float
    dropout: float
    bias: float


def simulate_scan(
    spec: LidarSpec,
    robot: Pose2D,
    scene: Boxes,
    rng: np.random.Generator | None,
    stamp: float = 0.0,
    *,
    then: ExtraNoise | None = None,
) -> tuple[Scan, np.ndarray]:
    """A scan from a robot at ``robot`` (true pose, map frame) in ``scene``.

    Noise (``range_noise``, ``dropout``) is drawn from ``rng``; ``rng=None`` gives the noise-free scan. ``then``:
    a further noise applied after it, in the same kernel call (:func:`sim2real.robots.gap_effects.sense_field`).
    Returns the scan and, per beam, the index of the box the noise-free beam hit (-1: none).
    """
    laser = spec.laser_pose(robot)
    angle_min, increment = _beam_layout(spec.fov_deg, spec.beams)
    angles = beam_angles(angle_min, increment, spec.beams) + laser.yaw
    zeros = _zeros(spec.beams)
    z = u = zeros
    noise = dropout = 0.0
    if rng is not None:  # the draws of the old code, in its order
        if spec.range_noise > 0:
            z, noise = rng.standard_normal(spec.beams), spec.range_noise
        if spec.dropout > 0:
            u, dropout = rng.random(spec.beams), spec.dropout
    extra = [0.0] * 4 if then is None else [1.0, then.noise, then.dropout, then.bias]
    z_then = zeros if then is None or then.z is None else then.z
    u_then = zeros if then is None or then.u is None else then.u
    settings = np.array([laser.x, laser.y, spec.range_max, 1.0, noise, dropout, 0.0, spec.range_min, *extra])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # rays parallel to a box side: inf slabs
        ranges, index = compiled().scan(np.cos(angles), np.sin(angles), scene.ray_table, settings, z, u, z_then, u_then)
    return Scan(ranges, angle_min, increment, spec.range_min, spec.range_max, stamp), index
