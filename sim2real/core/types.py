"""Sensor data as the robot reports it: a planar pose and a 2-D laser scan (ROS LaserScan conventions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose2D:
    """A planar pose in the map frame: position in metres, yaw in radians (counter-clockwise from +x)."""

    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Scan:
    """A laser scan in the laser frame, as sensor_msgs/LaserScan carries it.

    Attributes:
        ranges: (n,) distances in metres; NaN (or inf) where the beam has no valid return.
        angle_min: angle of the first beam in the laser frame, radians.
        angle_increment: angle between beams, radians.
        range_min: smallest valid range, metres.
        range_max: largest valid range, metres.
        stamp: acquisition time, seconds (robot clock; 0 when unknown).
    """

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float = 0.0
    range_max: float = float("inf")
    stamp: float = 0.0

    def angles(self) -> np.ndarray:
        """(n,) beam angles in the laser frame, radians."""
        return self.angle_min + self.angle_increment * np.arange(self.ranges.shape[0])

    def valid(self) -> np.ndarray:
        """(n,) mask of beams with a usable return."""
        r = self.ranges
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r >= self.range_min) & (r <= self.range_max)
