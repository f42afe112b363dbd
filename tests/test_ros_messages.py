"""Pure parts of the ROS backend: parameters, message conversion, frames, reconnection schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim2real.core.errors import ConfigError
from sim2real.core.types import Pose2D, Scan
from sim2real.experiment.config.presets import build_params, preset
from sim2real.robots.ros import messages as m
from sim2real.robots.ros.link import Backoff
from sim2real.robots.ros.params import RosParams


@pytest.mark.parametrize("name", ["ros", "ros_roborts", "ros_nav2"])
def test_presets_build_ros_params(name: str) -> None:
    params = build_params(RosParams, preset("backend", name), "backend")
    assert params.kind == "ros"
    assert params.name == name
    assert params.ros2 == (params.navigation == "nav2")


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("navigation", "teleport"),
        ("port", 0),
        ("goal_timeout_s", 0.0),
        ("pose_type", "nav_msgs/Odometry"),
        ("reconnect_factor", 0.5),
        ("min_valid_ranges", 1.5),
        ("map_offset", [0.1]),
        ("goal_yaw", "north"),
    ],
)
def test_bad_values_name_their_key(key: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f"backend.{key}"):
        build_params(RosParams, {**preset("backend", "ros"), key: value}, "backend")


@pytest.mark.parametrize("ros2", [False, True])
def test_stamps_round_trip(ros2: bool) -> None:
    stamp = m.stamp_msg(1700000000.25, ros2)
    assert set(stamp) == ({"sec", "nanosec"} if ros2 else {"secs", "nsecs"})
    assert m.stamp_seconds(stamp) == pytest.approx(1700000000.25, abs=1e-6)


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5, math.pi - 1e-3])
def test_yaw_quaternion_round_trip(yaw: float) -> None:
    assert m.quaternion_to_yaw(m.yaw_to_quaternion(yaw)) == pytest.approx(yaw)


def test_laser_scan_nan_and_inf_travel_as_null_and_come_back_as_nan() -> None:
    ranges = np.array([1.0, np.nan, np.inf, 2.5])
    msg = m.laser_scan_msg(Scan(ranges, -math.pi, 0.1, 0.15, 12.0), "laser", 12.5)
    assert msg["ranges"] == [1.0, None, None, 2.5]
    scan = m.parse_laser_scan(msg)
    assert np.isnan(scan.ranges[1]) and np.isnan(scan.ranges[2])
    assert scan.ranges[[0, 3]].tolist() == [1.0, 2.5]
    assert scan.stamp == pytest.approx(12.5)
    assert m.valid_fraction(scan) == 0.5


def test_parse_pose_reads_both_message_types() -> None:
    pose = Pose2D(1.2, 3.4, 0.7)
    with_cov = m.pose_with_covariance_msg(pose, "map", 5.0, 0.05)
    plain = m.pose_stamped_msg(pose, "map", 6.0, ros2=True)
    for msg, stamp in ((with_cov, 5.0), (plain, 6.0)):
        parsed, parsed_stamp, frame = m.parse_pose(msg)
        assert (parsed.x, parsed.y, parsed.yaw) == pytest.approx((1.2, 3.4, 0.7))
        assert parsed_stamp == pytest.approx(stamp)
        assert frame == "map"
    with pytest.raises(ValueError):
        m.parse_pose({"header": {}, "pose": {"position": {"x": None, "y": 1.0}}})


def test_field_and_map_frames_differ_by_the_offset() -> None:
    field_pose = Pose2D(0.5, 0.5, 1.0)
    map_pose = m.field_to_map(field_pose, (0.10, 0.10))
    assert (map_pose.x, map_pose.y, map_pose.yaw) == pytest.approx((0.6, 0.6, 1.0))
    assert m.map_to_field(map_pose, (0.10, 0.10)) == pytest.approx(field_pose)


def test_backoff_grows_to_its_cap() -> None:
    delays = Backoff(initial_s=0.5, factor=2.0, max_s=3.0, budget_s=10.0).delays()
    assert [next(delays) for _ in range(6)] == [0.5, 1.0, 2.0, 3.0, 3.0, 3.0]
