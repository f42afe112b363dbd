"""The LiDAR mount check of the real-robot backend: the first scans must fit the map at the localised pose.

A wrong backend.lidar.mount_yaw used to ruin learning silently (rewards 0/0/0 instead of 0/5/0): now the run stops
before the first move, naming the key and the mount that fits; backend.check_mount=false skips the check."""

from __future__ import annotations

import dataclasses
import math

import pytest

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.robot import EmulatedRobot
from sim2real.apps.emulator.server import RobotEmulator
from sim2real.core.errors import ConfigError
from sim2real.core.types import Pose2D
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_backend_params, build_world
from sim2real.robots.base import RobotUnavailable
from sim2real.robots.ros.backend import RosBackend, RosParams
from sim2real.robots.ros.mount import MIN_FIT, fit_mount, mount_problem
from sim2real.robots.sim import SimParams
from sim2real.sensing.lidar import LidarSpec

pytestmark = pytest.mark.timeout(120)

FAST = {"settle_s": 0.0, "connect_timeout_s": 2.0, "scan_timeout_s": 1.0, "pose_timeout_s": 1.0}


def mounted(yaw: float, preset_name: str = "twin") -> SimParams:
    params = build_backend_params(preset_name)
    return dataclasses.replace(params, lidar=dataclasses.replace(params.lidar, mount_yaw=yaw))


@pytest.mark.parametrize("preset_name", ["sim", "twin"])
@pytest.mark.parametrize("true_yaw", [0.0, math.pi, -math.pi / 2])
def test_a_wrong_mount_yaw_is_found_and_the_right_one_named(preset_name: str, true_yaw: float) -> None:
    world = build_world(arena="icra2019", case="1v2")
    robot = EmulatedRobot(world, mounted(true_yaw, preset_name), seed=1)
    scans, pose = [robot.scan(0.0) for _ in range(3)], robot.estimated_pose()
    right = fit_mount(scans, pose, world.arena, dataclasses.replace(LidarSpec(), mount_yaw=true_yaw))
    assert right.passes and right.configured >= MIN_FIT
    wrong = fit_mount(scans, pose, world.arena, LidarSpec())  # the default: RoboRTS's 1.57
    assert not wrong.passes and wrong.another_mount_fits
    assert abs(math.remainder(wrong.best.yaw - true_yaw, 2 * math.pi)) < math.radians(3)
    message = mount_problem(wrong, LidarSpec())
    assert "backend.lidar.mount_* do not fit" in message and "backend.lidar.mount_yaw=" in message
    assert "backend.check_mount=false" in message


def test_scans_that_fit_no_mount_say_so() -> None:
    """A robot localised somewhere else: no mount fits, and the message asks about localisation instead."""
    world = build_world(arena="icra2019", case="1v2")
    robot = EmulatedRobot(world, mounted(math.pi / 2, "sim"), seed=1)
    scans = [robot.scan(0.0) for _ in range(3)]
    elsewhere = Pose2D(4.0, 3.3, 0.7)
    found = fit_mount(scans, elsewhere, world.arena, LidarSpec())
    assert not found.passes and not found.another_mount_fits
    assert "is the robot localised where it stands" in mount_problem(found, LidarSpec())


def test_the_backend_stops_before_the_first_move_on_a_rotated_mount_and_the_check_can_be_skipped() -> None:
    world = build_world(arena="icra2019", case="1v2")
    with RobotEmulator(world, mounted(0.0), EmulatorFaults(), time_scale=1000.0) as emu:
        values = {**preset("backend", "ros"), "port": emu.port, **FAST}
        with pytest.raises(ConfigError, match=r"backend\.lidar\.mount_yaw=-?0\.0"):
            RosBackend(build_params(RosParams, values, "backend"), world)
        assert emu.goals_received == 0
        skipped = RosBackend(build_params(RosParams, {**values, "check_mount": False}, "backend"), world)
        skipped.close()
        fitting = {**values, "lidar": {**values.get("lidar", {}), "mount_yaw": 0.0}}
        RosBackend(build_params(RosParams, fitting, "backend"), world).close()  # the named mount passes


def test_sim2real_train_on_a_rotated_mount_exits_2_naming_the_key_and_leaves_nothing(train_cli, tmp_path, capsys):
    world = build_world(arena="icra2019", case="1v2")
    run_dir = tmp_path / "run"
    with RobotEmulator(world, mounted(0.0), EmulatorFaults(), time_scale=1000.0) as emu:
        args = ["algo=random", "backend=ros", f"backend.port={emu.port}", "backend.settle_s=0",
                "train.episodes=1", f"hydra.run.dir={run_dir}"]  # fmt: skip
        assert train_cli(args) == 2
        err = capsys.readouterr().err
        assert "configuration error: backend.lidar.mount_* do not fit the robot's LiDAR" in err
        assert not run_dir.exists() and emu.goals_received == 0


def test_a_robot_that_is_not_localised_where_it_stands_is_unavailable() -> None:
    world = build_world(arena="icra2019", case="1v2")
    with RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, map_offset=(2.3, 1.7)) as emu:
        values = {**preset("backend", "ros"), "port": emu.port, **FAST}  # the client expects the map at +0.10 m
        with pytest.raises(RobotUnavailable, match="do not fit the map at the localised pose"):
            RosBackend(build_params(RosParams, values, "backend"), world)
