import numpy as np
import pytest

from sim2real.core.types import Pose2D
from sim2real.core.types import Pose2D as P
from sim2real.sensing.lidar import LidarSpec, cast_rays, simulate_scan
from sim2real.world.geometry import Boxes, Rect, box_corners


def test_one_wall_exact_distances():
    wall = Boxes.from_rects([Rect(2.0, -5.0, 2.1, 5.0)])  # a wall whose face is the line x = 2
    angles = np.array([0.0, np.pi / 4, np.pi / 2, np.pi])
    distance, index = cast_rays((0.0, 0.0), angles, wall, max_range=10.0)
    assert distance[0] == pytest.approx(2.0)
    assert distance[1] == pytest.approx(2.0 * np.sqrt(2.0))
    assert np.isinf(distance[2]) and np.isinf(distance[3])  # parallel, and facing away
    assert index.tolist() == [0, 0, -1, -1]


def test_one_box_exact_distances_and_nearest_face():
    box = Boxes.from_rects([Rect(1.0, -0.5, 2.0, 0.5)])
    distance, _ = cast_rays((0.0, 0.0), np.array([0.0, np.arctan2(0.5, 1.0), 0.01 + np.arctan2(0.5, 1.0)]), box, 10.0)
    assert distance[0] == pytest.approx(1.0)  # the near face, not the far one at 2.0
    assert distance[1] == pytest.approx(np.hypot(1.0, 0.5))  # the corner
    assert np.isinf(distance[2])  # just past the corner


def test_rotated_box_and_corner_conversion():
    box = Boxes.from_poses([P(2.0, 0.0, np.pi / 4)], (1.0, 1.0))
    distance, _ = cast_rays((0.0, 0.0), np.array([0.0]), box, 10.0)
    assert distance[0] == pytest.approx(2.0 - np.sqrt(0.5))  # the diamond's corner
    again = Boxes.from_corners([box_corners(2.0, 0.0, np.pi / 4, 1.0, 1.0)])
    assert np.allclose(again.centre, box.centre) and np.allclose(again.half, box.half)
    assert np.cos(again.yaw[0] - np.pi / 4) == pytest.approx(1.0)


def test_max_range_cuts_returns():
    wall = Boxes.from_rects([Rect(5.0, -1.0, 5.1, 1.0)])
    distance, index = cast_rays((0.0, 0.0), np.array([0.0]), wall, max_range=4.0)
    assert np.isinf(distance[0]) and index[0] == -1


def test_simulated_scan_layout_noise_and_dropout():
    spec = LidarSpec(beams=360, range_noise=0.01, dropout=0.1, mount_x=0.0, mount_yaw=0.0)
    square = Boxes.from_rects([Rect(-3.0, -3.0, 3.0, 3.0)])  # seen from inside
    clean, _ = simulate_scan(spec, Pose2D(0.0, 0.0, 0.0), square, rng=None)
    assert clean.ranges.shape == (360,) and clean.angle_min == pytest.approx(-np.pi)
    assert clean.angle_increment == pytest.approx(np.deg2rad(1.0))
    assert clean.ranges[180] == pytest.approx(3.0)  # beam 180 points along +x
    noisy, _ = simulate_scan(spec, Pose2D(0.0, 0.0, 0.0), square, rng=np.random.default_rng(0))
    dropped = np.isnan(noisy.ranges)
    assert 0.05 < dropped.mean() < 0.15
    rel = noisy.ranges[~dropped] / clean.ranges[~dropped] - 1.0
    assert 0.007 < rel.std() < 0.013


def test_mounting_offset_and_robot_yaw():
    spec = LidarSpec(beams=4, mount_x=0.15, mount_yaw=np.pi / 2)
    laser = spec.laser_pose(Pose2D(1.0, 1.0, np.pi / 2))
    assert (laser.x, laser.y, laser.yaw) == pytest.approx((1.0, 1.15, np.pi))


def test_enemy_box_is_seen():
    spec = LidarSpec(beams=720, mount_x=0.0, mount_yaw=0.0, range_noise=0.0)
    enemy = Boxes.from_poses([P(2.0, 0.0, 0.0)], (0.6, 0.45))
    scan, hits = simulate_scan(spec, Pose2D(0.0, 0.0, 0.0), enemy, rng=None)
    assert np.nanmin(scan.ranges) == pytest.approx(1.7)
    assert (hits >= 0).sum() > 5


def test_invalid_spec_names_the_key():
    with pytest.raises(ValueError, match=r"lidar\.dropout"):
        LidarSpec(dropout=1.0)
