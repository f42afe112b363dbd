"""The reality gap: drawn once per seed, each parameter changing what it should, no gap = today's twin."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from sim2real.core.errors import ConfigError
from sim2real.core.types import Pose2D
from sim2real.envs.arena_env import ArenaEnv
from sim2real.envs.oracle import solve_field
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_arena_env
from sim2real.robots.gap_params import GapParams
from sim2real.robots.sim import SimParams
from sim2real.sensing.lidar import simulate_scan

GOLDEN = Path(__file__).parent / "data" / "twin_golden_rows.json"
ACTIONS = [0, 0, 1, 1, 0, 3, 2, 1, 0, 3]


def twin(**gap) -> dict:
    """The twin preset with ``backend.gap`` set to ``gap`` (on top of the gap=none preset)."""
    return {**preset("backend", "twin"), "gap": {**preset("gap", "none"), **gap}}


def preset_gap(level: str, seed: int = 0) -> dict:
    return twin(**{**preset("gap", level), "seed": seed})


def rows(env: ArenaEnv, seed: int, episodes: int = 3) -> list[list]:
    """The golden file's columns of a fixed action sequence: est_x, est_y, N_E, reward, exec_s, true_x, reached."""
    out = []
    obs, info = env.reset(seed=seed)
    for episode in range(episodes):
        if episode:
            env.reset()
        for action in ACTIONS:
            obs, reward, _, _, info = env.step(action)
            values = [obs[0], obs[1], int(obs[-1]), reward, info["exec_s"], info["true_x"], int(info["reached"])]
            out.append([round(float(v), 6) if isinstance(v, float | np.floating) else v for v in values])
    return out


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_gap_none_reproduces_the_twin_row_for_row(case):
    expected = json.loads(GOLDEN.read_text())[case]  # recorded from the twin before the gap model existed
    assert rows(build_arena_env(case=case, backend=twin()), seed=11) == expected
    assert rows(build_arena_env(case=case, backend="twin"), seed=11) == expected


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_the_field_oracle_of_no_gap_is_the_nominal_oracle(case):
    env = build_arena_env(case=case, backend="twin")
    field_oracle = solve_field(env.world, env.backend.field, env.lidar, env.detection_params)
    assert field_oracle.reward == env.oracle.reward == 8.0
    assert field_oracle.actions == env.oracle.actions


def test_the_draw_is_deterministic_per_seed_and_each_component_independent():
    def record(**gap):
        return build_arena_env(
            case="1v2", backend=preset_gap("strong") | {"gap": {**preset("gap", "strong"), **gap}}
        ).backend

    a, b, c = record(seed=3).field.record(), record(seed=3).field.record(), record(seed=4).field.record()
    assert a == b and a != c
    no_clutter = record(seed=3, clutter_rate=0.0).field.record()
    assert no_clutter["obstacles"] == a["obstacles"] and no_clutter["extra_boxes"] == a["extra_boxes"]
    less_shift = record(seed=3, obstacle_shift_m=0.05).field.record()
    assert less_shift["lidar_mount"] == a["lidar_mount"] and less_shift["extra_boxes"] != []
    env_a, env_b = (build_arena_env(case="1v2", backend=preset_gap("strong", 3)) for _ in range(2))
    assert rows(env_a, seed=5, episodes=2) == rows(env_b, seed=5, episodes=2)  # per-scan noise too


def _range_ahead(env: ArenaEnv, pose: Pose2D) -> float:
    """The noise-free range of the beam along the robot's +y (laser angle 0 with the RoboRTS mount)."""
    field = env.backend.field
    scan, _ = simulate_scan(field.lidar, pose, field.scene, rng=None)
    return float(scan.ranges[len(scan.ranges) // 2])


def test_a_displaced_obstacle_moves_the_scan_hit_points():
    nominal = build_arena_env(case="1v1", backend=twin())
    shifted = build_arena_env(case="1v1", backend=twin(obstacle_shift_m=0.1, seed=2))
    o4 = np.array(shifted.backend.field.record()["obstacles"][3])  # O4, 3.5..4.5 x 2.375..2.625 on the map
    dy = o4[:, 1].min() - 2.375
    assert abs(dy) > 0.01  # this seed moves it by a few centimetres
    pose = Pose2D(4.0, 1.5, 0.0)  # below O4; the laser (x + 0.15) looks at its lower face along +y
    assert _range_ahead(nominal, pose) == pytest.approx(2.375 - 1.5, abs=1e-9)
    assert _range_ahead(shifted, pose) == pytest.approx(2.375 - 1.5 + dy, abs=2e-3)


def test_clutter_produces_detections_where_there_are_none():
    def detections(clutter_rate):
        env = build_arena_env(case="1v1", backend=twin(clutter_rate=clutter_rate, seed=1))
        env.reset(seed=0)
        return [env.detect(env.backend.sense_in((0, 0))).count for _ in range(60)]

    assert sum(n > 0 for n in detections(0.0)) <= 3  # the start cell sees no enemy (twin noise: now and then)
    with_clutter = detections(3.0)
    assert sum(n > 0 for n in with_clutter) > 20


def test_a_lidar_mount_yaw_error_turns_the_detections_about_the_laser():
    cell = (2, 2)  # sees the 1v1 enemy at (4.5, 1.0)
    nominal = build_arena_env(case="1v1", backend=twin())
    turned = build_arena_env(case="1v1", backend=twin(lidar_yaw_deg=3.0, seed=5))
    error = turned.backend.field.lidar.mount_yaw - nominal.lidar.mount_yaw
    assert abs(np.rad2deg(error)) > 1.0

    def detected(env):
        x, y = env.world.grid.centre(cell)
        field = env.backend.field
        scan, _ = simulate_scan(field.lidar, Pose2D(x, y, 0.0), field.scene, rng=None)
        found = env.detect(type("Outcome", (), {"scan": scan, "estimated_pose": Pose2D(x, y, 0.0)})())
        return found.positions

    (p0,), (p1,) = detected(nominal), detected(turned)
    laser = np.array(nominal.world.grid.centre(cell)) + np.array([0.15, 0.0])  # the laser mount, robot yaw 0
    c, s = np.cos(-error), np.sin(-error)
    expected = laser + np.array([[c, -s], [s, c]]) @ (p0 - laser)  # the detector assumes the nominal mount
    assert np.linalg.norm(p1 - p0) > 0.05
    assert np.linalg.norm(p1 - expected) < 0.04


def test_localisation_bias_moves_where_the_robot_stops_not_what_it_believes():
    env = build_arena_env(case="1v1", backend=twin(localisation_bias_m=0.1, seed=3) | {"stop_noise": 0.0})
    error = env.backend.field.localisation
    assert abs(error.dx) + abs(error.dy) > 0.02
    env.reset(seed=0)
    obs, _, _, _, info = env.step(1)  # north, to the centre of cell (1, 0): (0.5, 1.5)
    assert info["reached"]
    assert (info["true_x"], info["true_y"]) == pytest.approx((0.5 - error.dx, 1.5 - error.dy), abs=1e-9)
    assert (obs[0], obs[1]) == pytest.approx((0.5, 1.5), abs=0.2)  # it believes it is there (5 cm AMCL noise)


def test_extra_boxes_missing_obstacles_and_a_scaled_field_change_the_world():
    env = build_arena_env(case="1v2", backend=twin(extra_boxes=3, missing_obstacles=1, field_scale=0.02, seed=0))
    record = env.backend.field.record()
    assert len(record["extra_boxes"]) == 3 and len(record["missing_obstacles"]) == 1
    assert len(record["obstacles"]) == 6  # the seven map obstacles, one missing
    assert record["field_bounds"] != [0.0, 0.0, 8.0, 5.0]
    assert env.backend.field.n_static == 1 + 6 + 3
    assert env.world.arena.obstacles[0].name == "O1" and len(env.world.arena.obstacles) == 7  # the map is nominal


def test_time_spread_and_speed_error_change_the_move_time():
    def move_times(**gap):
        env = build_arena_env(case="1v1", backend=twin(**gap) | {"time_jitter": 0.0, "nav_failure_prob": 0.0})
        env.reset(seed=0)
        return [env.step(a)[4]["robot_s"] for a in (1, 3, 1, 3)]

    assert move_times() == pytest.approx([10.0] * 4)  # 2 s planning + 1 m at 0.25 m/s + 4 s settling
    spread = move_times(planning_spread=0.5, travel_spread=0.3, speed_error=0.2, seed=1)
    assert len(set(spread)) == 4 and all(6.0 < t < 30.0 for t in spread)


def test_navigation_failures_of_the_gap_add_to_the_backend_ones():
    env = build_arena_env(case="1v1", backend=twin(nav_failure_prob=0.5) | {"nav_failure_prob": 0.0})
    env.reset(seed=0)
    failed = sum("navigation failed" in env.step([1, 3][t % 2])[4]["message"] for t in range(40))
    assert 10 <= failed <= 30


@pytest.mark.parametrize(
    ("gap", "key"),
    [
        ({"obstacle_shift_m": -0.1}, "backend.gap.obstacle_shift_m"),
        ({"lidar_yaw_deg": float("nan")}, "backend.gap.lidar_yaw_deg"),
        ({"clutter_rate": float("inf")}, "backend.gap.clutter_rate"),
        ({"dropout": 0.95}, "backend.gap.dropout"),
        ({"nav_failure_prob": 1.5}, "backend.gap.nav_failure_prob"),
        ({"extra_boxes": -1}, "backend.gap.extra_boxes"),
        ({"extra_box_size_m": [0.5, 0.2]}, "backend.gap.extra_box_size_m"),
        ({"clutter_beams": 1}, "backend.gap.clutter_beams"),
        ({"map_offset": [0.1, float("nan")]}, "backend.gap.map_offset"),
    ],
)
def test_bad_gap_values_name_the_key(gap, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        build_params(SimParams, twin(**gap), "backend")


def test_bad_gap_values_stop_the_cli_naming_the_key(train_cli, tmp_path, capsys):
    run_dir = tmp_path / "run"
    args = ["algo=random", "backend=twin", "gap=mild", "backend.gap.obstacle_shift_m=-0.2", f"hydra.run.dir={run_dir}"]
    assert train_cli(args) == 2
    assert "backend.gap.obstacle_shift_m = -0.2 must not be negative" in capsys.readouterr().err
    assert not run_dir.exists()
    assert train_cli(["algo=random", "backend.gap.range_noise=nan", f"hydra.run.dir={run_dir}"]) == 2
    assert "backend.gap.range_noise" in capsys.readouterr().err


def test_every_preset_is_a_valid_gap_and_only_none_is_inactive():
    for level in ("none", "mild", "strong"):
        params = build_params(GapParams, preset("gap", level), "backend.gap")
        assert params.name == level and params.active == (level != "none")
    assert yaml.safe_load((Path(__file__).parents[1] / "conf" / "gap" / "mild.yaml").read_text())["name"] == "mild"


def test_the_expected_optimum_probes_are_independent_of_each_other():
    env = build_arena_env(case="1v1", backend=twin(localisation_drift_m=0.05, seed=0) | {"stop_noise": 0.0})
    env.reset(seed=0)
    error = env.backend.field.localisation
    offsets = []
    for _ in range(200):  # one move's drift each: a random walk over the probes would wander ~0.7 m
        env.backend.sense_in((2, 2))
        offsets.append(np.hypot(env.backend.true_pose.x - (2.5 - error.dx), env.backend.true_pose.y - (2.5 - error.dy)))
    assert max(offsets) < 0.3 and np.mean(offsets) < 0.1
    assert not env.backend._drift.any()
