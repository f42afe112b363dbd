"""ROS messages as rosbridge carries them (JSON dicts), and their conversion to and from sim2real's types.

Pure functions, no roslibpy: the backend and the emulator share them. ROS 1 stamps are ``{secs, nsecs}``, ROS 2
stamps ``{sec, nanosec}``; both are read. LaserScan ranges that are NaN or inf travel as JSON ``null``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sim2real.core.types import Pose2D, Scan

Msg = dict[str, Any]

#: ROS 1 actionlib_msgs/GoalStatus values.
PENDING, ACTIVE, PREEMPTED, SUCCEEDED, ABORTED, REJECTED, PREEMPTING, RECALLING, RECALLED, LOST = range(10)
ROS1_STATUS_NAMES: tuple[str, ...] = ("PENDING", "ACTIVE", "PREEMPTED", "SUCCEEDED", "ABORTED", "REJECTED")
ROS1_STATUS_NAMES += ("PREEMPTING", "RECALLING", "RECALLED", "LOST")
#: ROS 2 action_msgs/GoalStatus values.
ROS2_UNKNOWN, ROS2_ACCEPTED, ROS2_EXECUTING, ROS2_CANCELING, ROS2_SUCCEEDED, ROS2_CANCELED, ROS2_ABORTED = range(7)
ROS2_STATUS_NAMES = ("UNKNOWN", "ACCEPTED", "EXECUTING", "CANCELING", "SUCCEEDED", "CANCELED", "ABORTED")


def stamp_msg(t: float, ros2: bool = False) -> Msg:
    """A header stamp for ``t`` seconds (robot clock)."""
    secs = math.floor(t)
    nsecs = min(round((t - secs) * 1e9), 999_999_999)
    return {"sec": secs, "nanosec": nsecs} if ros2 else {"secs": secs, "nsecs": nsecs}


def stamp_seconds(stamp: Mapping[str, Any] | None) -> float:
    """Seconds of a ROS 1 or ROS 2 stamp (0 when missing)."""
    if not stamp:
        return 0.0
    secs = stamp.get("secs", stamp.get("sec", 0))
    nsecs = stamp.get("nsecs", stamp.get("nanosec", 0))
    return float(secs) + 1e-9 * float(nsecs)


def header_msg(t: float, frame_id: str, ros2: bool = False) -> Msg:
    header: Msg = {"stamp": stamp_msg(t, ros2), "frame_id": frame_id}
    if not ros2:
        header["seq"] = 0
    return header


def yaw_to_quaternion(yaw: float) -> Msg:
    """A planar rotation by ``yaw`` radians about z."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw), "w": math.cos(0.5 * yaw)}


def quaternion_to_yaw(q: Mapping[str, Any]) -> float:
    """The yaw (radians, about z) of a quaternion."""
    x, y, z, w = (float(q.get(k, 0.0)) for k in ("x", "y", "z", "w"))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_msg(pose: Pose2D) -> Msg:
    """geometry_msgs/Pose of a planar pose."""
    return {"position": {"x": pose.x, "y": pose.y, "z": 0.0}, "orientation": yaw_to_quaternion(pose.yaw)}


def pose_stamped_msg(pose: Pose2D, frame_id: str, t: float, ros2: bool = False) -> Msg:
    """geometry_msgs/PoseStamped; ``t`` = 0 means "latest transform" to the navigation stack."""
    return {"header": header_msg(t, frame_id, ros2), "pose": pose_msg(pose)}


def pose_with_covariance_msg(pose: Pose2D, frame_id: str, t: float, sigma: float, ros2: bool = False) -> Msg:
    """geometry_msgs/PoseWithCovarianceStamped with a diagonal covariance (``sigma`` metres / radians)."""
    covariance = [0.0] * 36
    for i in (0, 7, 35):
        covariance[i] = sigma * sigma
    return {"header": header_msg(t, frame_id, ros2), "pose": {"pose": pose_msg(pose), "covariance": covariance}}


def parse_pose(msg: Mapping[str, Any]) -> tuple[Pose2D, float, str]:
    """(pose, stamp seconds, frame_id) of a PoseStamped or PoseWithCovarianceStamped message.

    Raises:
        ValueError: when the message has neither shape or holds non-finite numbers.
    """
    pose = msg.get("pose")
    if isinstance(pose, Mapping) and isinstance(pose.get("pose"), Mapping):
        pose = pose["pose"]  # PoseWithCovarianceStamped: pose.pose
    if not isinstance(pose, Mapping) or "position" not in pose:
        raise ValueError(f"not a PoseStamped or PoseWithCovarianceStamped message: keys {sorted(msg)}")
    p, q = pose["position"], pose.get("orientation", {"w": 1.0})
    values = [p.get("x"), p.get("y")]
    if any(v is None or not math.isfinite(float(v)) for v in values):
        raise ValueError(f"pose message holds non-finite position {values}")
    header = msg.get("header", {})
    result = Pose2D(float(p["x"]), float(p["y"]), quaternion_to_yaw(q))
    return result, stamp_seconds(header.get("stamp")), str(header.get("frame_id", ""))


def laser_scan_msg(scan: Scan, frame_id: str, t: float, ros2: bool = False) -> Msg:
    """sensor_msgs/LaserScan of a scan; NaN and inf ranges become ``None`` (JSON null), as rosbridge sends them."""
    ranges = [float(r) if math.isfinite(r) else None for r in np.asarray(scan.ranges, dtype=float)]
    n = len(ranges)
    return {
        "header": header_msg(t, frame_id, ros2),
        "angle_min": float(scan.angle_min),
        "angle_max": float(scan.angle_min + scan.angle_increment * max(n - 1, 0)),
        "angle_increment": float(scan.angle_increment),
        "time_increment": 0.0,
        "scan_time": 0.1,
        "range_min": float(scan.range_min),
        "range_max": float(scan.range_max) if math.isfinite(scan.range_max) else 1e9,
        "ranges": ranges,
        "intensities": [],
    }


def parse_laser_scan(msg: Mapping[str, Any]) -> Scan:
    """A :class:`Scan` (laser frame, stamp in robot-clock seconds) from a LaserScan message; null -> NaN.

    Raises:
        ValueError: when a required field is missing.
    """
    try:
        values: Sequence[Any] = msg["ranges"]
        ranges = np.array([np.nan if r is None else float(r) for r in values], dtype=float)
        ranges[~np.isfinite(ranges)] = np.nan
        return Scan(
            ranges=ranges,
            angle_min=float(msg["angle_min"]),
            angle_increment=float(msg["angle_increment"]),
            range_min=float(msg.get("range_min", 0.0)),
            range_max=float(msg.get("range_max", np.inf)),
            stamp=stamp_seconds(msg.get("header", {}).get("stamp")),
        )
    except (KeyError, TypeError) as err:
        raise ValueError(f"not a LaserScan message: {err!r}") from err


def valid_fraction(scan: Scan) -> float:
    """Fraction of beams with a usable return (0 for an empty scan)."""
    n = scan.ranges.shape[0]
    return float(np.count_nonzero(scan.valid()) / n) if n else 0.0


def field_to_map(pose: Pose2D, offset: Sequence[float]) -> Pose2D:
    """Field (arena) frame -> robot map frame: map = field + offset (metres); yaw unchanged."""
    return Pose2D(pose.x + float(offset[0]), pose.y + float(offset[1]), pose.yaw)


def map_to_field(pose: Pose2D, offset: Sequence[float]) -> Pose2D:
    """Robot map frame -> field (arena) frame."""
    return Pose2D(pose.x - float(offset[0]), pose.y - float(offset[1]), pose.yaw)


def action_message_type(action_type: str, suffix: str) -> str:
    """ROS 1 actionlib topic type: ``move_base_msgs/MoveBaseAction`` + ``Goal`` -> ``.../MoveBaseActionGoal``."""
    return f"{action_type}{suffix}"
