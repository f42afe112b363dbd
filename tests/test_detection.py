import numpy as np
import pytest

from sim2real.core.types import Pose2D, Scan
from sim2real.envs.oracle import visibility_map
from sim2real.experiment.factory import build_arena_env
from sim2real.sensing.detection import DetectionParams, detect_enemies
from sim2real.sensing.lidar import simulate_scan
from sim2real.sensing.visibility import static_scene
from sim2real.world.geometry import Boxes, box_corners, convex_polygons_overlap


def _env(enemies, target=1):
    return build_arena_env(case={"name": "t", "start": [0.5, 0.5], "enemies": enemies, "target": target})


def _free_poses(env, n, rng):
    """Random poses where the robot footprint is clear of walls, obstacles and enemies."""
    arena, boxes = env.world.arena, env.world.case.enemy_boxes(env.world.enemy_size)
    poses = []
    while len(poses) < n:
        x, y, yaw = rng.uniform(0.4, 7.6), rng.uniform(0.4, 4.6), rng.uniform(-np.pi, np.pi)
        robot = box_corners(x, y, yaw, 0.6, 0.45)
        if any(convex_polygons_overlap(robot, o.inflated(0.05).corners()) for o in arena.obstacles):
            continue
        if any(np.hypot(x - b[:, 0].mean(), y - b[:, 1].mean()) < 0.8 for b in boxes):
            continue
        poses.append(Pose2D(x, y, yaw))
    return poses


def test_empty_field_has_no_enemy_from_random_free_poses():
    env = _env([], target=0)
    rng = np.random.default_rng(1)
    for pose in _free_poses(env, 200, rng):
        scan, _ = simulate_scan(env.lidar, pose, env.backend.scene, rng)  # with the sim preset's noise
        detection = detect_enemies(scan, pose, env.world.arena, env.lidar, env.detection_params)
        assert detection.count == 0, (pose, detection.positions)


def _unoccluded(env, pose, hits, n_static):
    """Enemies whose every beam in an empty field also hits them in the full scene (nothing hides a part)."""
    boxes = env.world.case.enemy_boxes(env.world.enemy_size)
    result = []
    for k, box in enumerate(boxes):
        _, alone = simulate_scan(env.lidar, pose, Boxes.from_corners([box]), rng=None)
        in_scene = np.sum(hits == n_static + k)
        result.append(bool(in_scene == np.sum(alone >= 0) and in_scene >= env.detection_params.min_points))
    return np.array(result)


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_each_enemy_found_within_15cm_noise_free(case):
    """Every enemy in full view is detected within 0.15 m; partly hidden ones within 0.35 m."""
    env = build_arena_env(case=case)
    enemies = np.array([[x, y] for x, y, _ in env.world.case.enemies])
    n_static = len(static_scene(env.world.arena))
    rng = np.random.default_rng(2)
    in_view = 0
    for pose in _free_poses(env, 150, rng):
        scan, hits = simulate_scan(env.lidar, pose, env.backend.scene, rng=None)
        detection = detect_enemies(scan, pose, env.world.arena, env.lidar, env.detection_params)
        for k, visible in enumerate(_unoccluded(env, pose, hits, n_static)):
            error = np.min(np.hypot(*(detection.positions - enemies[k]).T), initial=np.inf)
            if visible:
                in_view += 1
                assert error < 0.15, (pose, k, detection.positions)
            elif np.isfinite(error) and error < 0.6:
                assert error < 0.35, (pose, k, detection.positions)
        for position in detection.positions:  # and nothing else is reported
            assert np.min(np.hypot(*(enemies - position).T)) < 0.35, (pose, position)
    assert in_view > 50


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_noise_free_detection_agrees_with_ground_truth_on_free_cells(case):
    env = build_arena_env(case=case)
    truth = visibility_map(env.world, env.lidar, env.detection_params.min_points)
    cells = env.world.grid.free_cells()
    agree = 0
    for cell in cells:
        pose = Pose2D(*env.world.grid.centre(cell), 0.0)
        scan, _ = simulate_scan(env.lidar, pose, env.backend.scene, rng=None)
        agree += detect_enemies(scan, pose, env.world.arena, env.lidar).count == truth[cell]
    assert agree / len(cells) >= 0.99


def test_detection_uses_the_estimated_pose_and_plain_scans():
    """A hand-made scan: a 0.6 m face 2 m ahead of the laser, in an open field."""
    env = _env([], target=0)
    lidar = env.lidar
    angles = lidar.angle_min + lidar.angle_increment * np.arange(lidar.beams)
    ranges = np.full(lidar.beams, np.nan)
    face = np.abs(2.0 * np.tan(angles)) <= 0.3
    ranges[face & (np.cos(angles) > 0)] = 2.0 / np.cos(angles[face & (np.cos(angles) > 0)])
    scan = Scan(ranges, lidar.angle_min, lidar.angle_increment, lidar.range_min, lidar.range_max)
    # the laser is mounted at yaw +90 deg, so its +x points north from a robot at yaw 0
    pose = Pose2D(2.5, 1.0, 0.0)
    detection = detect_enemies(scan, pose, env.world.arena, lidar)
    assert detection.count == 1
    laser = lidar.laser_pose(pose)
    assert detection.positions[0][0] == pytest.approx(laser.x, abs=0.02)
    assert 2.1 < detection.positions[0][1] - laser.y < 2.4  # behind the face
    shifted = detect_enemies(scan, Pose2D(3.5, 1.0, 0.0), env.world.arena, lidar)
    assert shifted.positions[0][0] == pytest.approx(laser.x + 1.0, abs=0.02)


def test_nan_and_inf_ranges_are_no_return():
    env = _env([], target=0)
    lidar = env.lidar
    ranges = np.full(lidar.beams, np.inf)
    ranges[::2] = np.nan
    scan = Scan(ranges, lidar.angle_min, lidar.angle_increment, lidar.range_min, lidar.range_max)
    assert detect_enemies(scan, Pose2D(1.0, 1.0, 0.0), env.world.arena, lidar).count == 0


def test_params_validation_names_the_key():
    with pytest.raises(ValueError, match=r"detection\.max_radius"):
        DetectionParams(max_radius=-1.0)
