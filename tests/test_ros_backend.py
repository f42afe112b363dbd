"""RosBackend against the robot emulator over real WebSockets on loopback: normal runs and every fault.

The emulator runs at time_scale 1000 (a 6 s move takes 6 ms); every wait in the backend is bounded by the short
timeouts below, and every test has a pytest-timeout.
"""

from __future__ import annotations

import _thread
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import EmulatorTopics, RobotEmulator
from sim2real.core.types import Pose2D
from sim2real.envs.oracle import solve_case
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_arena_env, build_world
from sim2real.robots.base import RobotUnavailable
from sim2real.robots.ros.backend import RosBackend, RosParams
from sim2real.robots.sim import SimParams
from sim2real.world.build import World

pytestmark = pytest.mark.timeout(60)

FAST = {
    "settle_s": 0.0,
    "connect_timeout_s": 2.0,
    "goal_timeout_s": 1.0,
    "cancel_timeout_s": 0.5,
    "scan_timeout_s": 0.4,
    "pose_timeout_s": 0.4,
    "reconnect_initial_s": 0.1,
    "reconnect_max_s": 0.4,
    "reconnect_budget_s": 2.0,
}


@pytest.fixture(scope="module")
def world() -> World:
    return build_world(arena="icra2019", case="1v2")


@pytest.fixture
def emulator(world: World) -> Iterator[RobotEmulator]:
    emu = RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, publish_hz=50.0)
    emu.start()
    yield emu
    emu.stop()


def ros_values(emu: RobotEmulator, preset_name: str = "ros", **overrides: Any) -> dict[str, Any]:
    return {**preset("backend", preset_name), "port": emu.port, **FAST, **overrides}


def make_backend(world: World, emu: RobotEmulator, preset_name: str = "ros", **overrides: Any) -> RosBackend:
    return RosBackend(build_params(RosParams, ros_values(emu, preset_name, **overrides), "backend"), world)


@pytest.fixture
def backend(world: World, emulator: RobotEmulator) -> Iterator[RosBackend]:
    ros = make_backend(world, emulator)
    yield ros
    ros.close()


def east_of_start(world: World) -> Pose2D:
    row, col = world.grid.cell_of(*world.case.start)
    return Pose2D(*world.grid.centre((row, col + 1)), 0.0)


def wait_until(condition, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


# ------------------------------------------------------------------------------------------------ normal runs
@pytest.mark.parametrize("preset_name", ["ros", "ros_roborts", "ros_nav2"])
def test_oracle_actions_earn_the_oracle_reward_through_rosbridge(
    world: World, emulator: RobotEmulator, preset_name: str
) -> None:
    """Frames, stamps, scans and detection all line up: the oracle's plan earns its reward on the emulator."""
    env = build_arena_env(case="1v2", backend=ros_values(emulator, preset_name))
    try:
        oracle = solve_case(env.world, env.lidar, env.detection_params.min_points)
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        total, exec_s = 0.0, []
        for action in oracle.actions:
            obs, reward, terminated, truncated, info = env.step(action)
            assert info["reached"], info["message"]
            assert np.isnan(info["true_x"]) and info["true_visible"] == -1
            total += reward
            exec_s.append(info["exec_s"])
        assert truncated and not terminated
        assert total >= oracle.reward - 1  # one detection miss allowed for localisation and range noise
        assert min(exec_s) > 0
        assert env.backend.measures_time and env.backend.real_time_factor == 1.0
    finally:
        env.close()
    if preset_name == "ros_roborts":
        assert emulator.forwarded_paths >= len(oracle.actions)


def test_scan_and_pose_come_from_after_the_move(backend: RosBackend, world: World) -> None:
    start = backend.reset(world.case.start_pose)
    before = time.time()
    outcome = backend.move_to(east_of_start(world))
    assert outcome.reached
    assert outcome.scan.stamp >= before > start.scan.stamp
    assert outcome.estimated_pose.x == pytest.approx(east_of_start(world).x, abs=0.1)
    assert outcome.robot_s > 0


# ------------------------------------------------------------------------------------------------ refused goals
@pytest.mark.parametrize(
    ("goal", "why"),
    [(Pose2D(0.5, -0.5), "outside the field"), (Pose2D(2.5, 0.5), "beyond backend.max_goal_distance_m")],
)
def test_refused_goals_are_never_sent(
    backend: RosBackend, emulator: RobotEmulator, world: World, goal: Pose2D, why: str
) -> None:
    backend.reset(world.case.start_pose)
    sent = emulator.goals_received
    before = time.time()
    outcome = backend.move_to(goal)
    assert not outcome.reached and why in outcome.message
    assert emulator.goals_received == sent
    assert outcome.scan.stamp >= before  # fresh sensor data even for a refused goal


# ------------------------------------------------------------------------------------------------ goal faults
def test_aborted_goal_is_a_failed_move_and_is_retried(world: World, emulator: RobotEmulator) -> None:
    backend = make_backend(world, emulator, goal_retries=1)
    try:
        backend.reset(world.case.start_pose)
        emulator.faults.abort_goals = True
        sent = emulator.goals_received
        outcome = backend.move_to(east_of_start(world))
        assert not outcome.reached
        assert "ABORTED" in outcome.message and "attempt 2" in outcome.message
        assert emulator.goals_received == sent + 2
        emulator.faults.abort_goals = False
        assert backend.move_to(east_of_start(world)).reached  # the run continues
    finally:
        backend.close()


@pytest.mark.parametrize("preset_name", ["ros", "ros_nav2"])
def test_goal_that_never_finishes_times_out_and_is_cancelled(
    world: World, emulator: RobotEmulator, preset_name: str
) -> None:
    backend = make_backend(world, emulator, preset_name, goal_timeout_s=0.3)
    try:
        backend.reset(world.case.start_pose)
        emulator.faults.hang_goals = True
        began = time.monotonic()
        outcome = backend.move_to(east_of_start(world))
        assert not outcome.reached and "timed out" in outcome.message
        assert 0.3 <= time.monotonic() - began < 3.0
        assert emulator.cancels_received >= 1
    finally:
        backend.close()


def test_ctrl_c_cancels_the_active_goal(backend: RosBackend, emulator: RobotEmulator, world: World) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.hang_goals = True
    sent = emulator.goals_received
    timer = threading.Thread(
        target=lambda: wait_until(lambda: emulator.goals_received > sent) and _thread.interrupt_main(), daemon=True
    )
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        backend.move_to(east_of_start(world))
    assert wait_until(lambda: emulator.cancels_received >= 1)


# ------------------------------------------------------------------------------------------------ connection
def test_connection_lost_mid_move_reconnects_and_resubscribes(
    backend: RosBackend, emulator: RobotEmulator, world: World
) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.hang_goals = True
    emulator.faults.drop_after_goals = emulator.goals_received + 1
    emulator.faults.down_s = 0.3
    outcome = backend.move_to(east_of_start(world))
    assert not outcome.reached and "connection dropped" in outcome.message
    assert backend.link.reconnects == 1
    emulator.faults.hang_goals = False
    before = time.time()
    again = backend.move_to(east_of_start(world))  # fresh scans arrive on the new connection
    assert again.reached and again.scan.stamp >= before


def test_connection_that_does_not_come_back_raises_robot_unavailable(
    backend: RosBackend, emulator: RobotEmulator, world: World
) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.drop_after_goals = emulator.goals_received + 1
    emulator.faults.down_s = float("inf")
    began = time.monotonic()
    with pytest.raises(RobotUnavailable, match=r"reconnect budget") as lost:
        backend.move_to(east_of_start(world))
    assert time.monotonic() - began < 15.0
    assert "resume=" not in str(lost.value)  # the runner adds the resume command, once


def test_no_rosbridge_raises_robot_unavailable(world: World) -> None:
    params = build_params(RosParams, {**preset("backend", "ros"), "port": 1, "connect_timeout_s": 0.5}, "backend")
    with pytest.raises(RobotUnavailable, match="no rosbridge"):
        RosBackend(params, world)


def test_no_action_server_raises_robot_unavailable(world: World) -> None:
    topics = EmulatorTopics(ros1_actions={})
    with (
        RobotEmulator(world, SimParams(), time_scale=1000.0, topics=topics) as emu,
        pytest.raises(RobotUnavailable, match="no navigation action server /move_base"),
    ):
        make_backend(world, emu, connect_timeout_s=0.5)


# ------------------------------------------------------------------------------------------------ sensor faults
@pytest.mark.parametrize("fault", ["stop_scans", "stale_scans"])
def test_missing_or_stale_scans_raise_robot_unavailable(
    backend: RosBackend, emulator: RobotEmulator, world: World, fault: str
) -> None:
    backend.reset(world.case.start_pose)
    setattr(emulator.faults, fault, True)
    time.sleep(0.1)  # stale scans: their stamp freezes before the goal is sent
    with pytest.raises(RobotUnavailable, match="no usable LaserScan"):
        backend.move_to(east_of_start(world))


def test_scans_that_pause_briefly_are_waited_for(backend: RosBackend, emulator: RobotEmulator, world: World) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.stop_scans = True
    threading.Timer(0.2, lambda: setattr(emulator.faults, "stop_scans", False)).start()
    outcome = backend.move_to(east_of_start(world))
    assert outcome.reached and np.isfinite(outcome.scan.ranges).any()


def test_null_ranges_become_nan_and_detection_still_runs(world: World, emulator: RobotEmulator) -> None:
    env = build_arena_env(case="1v2", backend=ros_values(emulator))
    try:
        env.reset(seed=0)
        emulator.faults.nan_fraction = 0.3
        time.sleep(0.05)
        obs, _, _, _, info = env.step(0)
        scan = env.backend.scans.latest().value
        assert 0.15 < np.isnan(scan.ranges).mean() < 0.45
        assert env.observation_space.contains(obs) and info["reached"]
    finally:
        env.close()


def test_blind_lidar_raises_robot_unavailable(backend: RosBackend, emulator: RobotEmulator, world: World) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.nan_fraction = 1.0
    with pytest.raises(RobotUnavailable, match="0% valid beams"):
        backend.move_to(east_of_start(world))


def test_no_pose_raises_robot_unavailable(world: World, emulator: RobotEmulator) -> None:
    emulator.faults.no_pose = True
    backend = make_backend(world, emulator)
    try:
        with pytest.raises(RobotUnavailable, match="no pose on /amcl_pose"):
            backend.reset(world.case.start_pose)
    finally:
        backend.close()


def test_reset_drives_the_robot_back_to_the_start(backend: RosBackend, world: World) -> None:
    backend.reset(world.case.start_pose)
    assert backend.move_to(east_of_start(world)).reached
    outcome = backend.reset(world.case.start_pose)
    start = world.case.start_pose
    assert outcome.estimated_pose.x == pytest.approx(start.x, abs=0.1)
    assert outcome.estimated_pose.y == pytest.approx(start.y, abs=0.1)


def test_latency_delays_but_never_mixes_in_old_sensor_data(
    backend: RosBackend, emulator: RobotEmulator, world: World
) -> None:
    backend.reset(world.case.start_pose)
    emulator.faults.latency_s = 0.1
    before = time.time()
    outcome = backend.move_to(east_of_start(world))
    assert outcome.reached
    assert outcome.robot_s >= 0.1  # the goal's result arrives 0.1 s late (and the scan stamped after it later)
    assert outcome.scan.stamp >= before
    assert outcome.estimated_pose.x == pytest.approx(east_of_start(world).x, abs=0.1)


def test_map_offset_converts_between_map_and_field_frames(world: World) -> None:
    with RobotEmulator(world, SimParams(), time_scale=1000.0, map_offset=(1.0, 2.0), publish_hz=50.0) as emu:
        backend = make_backend(world, emu, map_offset=[1.0, 2.0])
        try:
            pose = backend.reset(world.case.start_pose).estimated_pose
            goal = east_of_start(world)
            moved = backend.move_to(goal)
        finally:
            backend.close()
    assert (pose.x, pose.y) == pytest.approx((world.case.start_pose.x, world.case.start_pose.y), abs=0.05)
    assert moved.reached and (moved.estimated_pose.x, moved.estimated_pose.y) == pytest.approx(
        (goal.x, goal.y), abs=0.05
    )


def test_a_wrong_map_offset_fails_loudly_at_reset(world: World) -> None:
    with RobotEmulator(world, SimParams(), time_scale=1000.0, map_offset=(1.0, 2.0), publish_hz=50.0) as emu:
        backend = make_backend(world, emu, map_offset=[0.0, 0.0])  # the robot seems to stand at (1.5, 2.5)
        try:
            with pytest.raises(RobotUnavailable, match="could not drive the robot to the start"):
                backend.reset(world.case.start_pose)  # the goal lands off the robot's map: aborted, twice
        finally:
            backend.close()
