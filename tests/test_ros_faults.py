"""RosBackend against the emulator speaking like particular bridges and clocks: slow and fast robot clocks,
reconnection as fast as configured, bridges without ROS 2 actions or with other types, a connection lost while
waiting for a scan, goal ids, and why every move failed (``outcome``)."""

from __future__ import annotations

import contextlib
import random
import re
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import EmulatorTopics, RobotEmulator
from sim2real.core.types import Pose2D
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_world
from sim2real.robots.base import OUTCOMES, RobotUnavailable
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
    "reconnect_max_s": 0.2,
    "reconnect_budget_s": 3.0,
}


@pytest.fixture(scope="module")
def world() -> World:
    return build_world(arena="icra2019", case="1v2")


def emulator(world: World, **kwargs: Any) -> RobotEmulator:
    kwargs = {"time_scale": 1000.0, "publish_hz": 50.0, **kwargs}
    return RobotEmulator(world, SimParams(), kwargs.pop("faults", EmulatorFaults()), **kwargs).start()


def backend(world: World, emu: RobotEmulator, preset_name: str = "ros", **overrides: Any) -> RosBackend:
    values = {**preset("backend", preset_name), "port": emu.port, **FAST, **overrides}
    return RosBackend(build_params(RosParams, values, "backend"), world)


@pytest.fixture
def emu(world: World) -> Iterator[RobotEmulator]:
    started = emulator(world)
    yield started
    started.stop()


def cell_pose(world: World, d_row: int, d_col: int) -> Pose2D:
    row, col = world.grid.cell_of(*world.case.start)
    return Pose2D(*world.grid.centre((row + d_row, col + d_col)), 0.0)


# ------------------------------------------------------------------------------------- 5: robot clocks
@pytest.mark.parametrize(("rate", "offset_s"), [(0.5, 0.0), (0.8, 0.0), (2.4, 0.0), (1.0, -3600.0)])
def test_robot_clock_slower_faster_or_offset_from_real_time(world: World, rate: float, offset_s: float) -> None:
    """A slow Gazebo /clock broke sensing: the old bound (local clock + the largest stamp - arrival of the last
    100 messages) ran ahead of a slow robot clock by (1 - rate) x the window, so at 0.5x scans never counted and
    at 0.8x a refused move cost a second. Now moves, refused moves and resets work at any rate and offset, refused
    moves cost about one scan period, and data is never older than the move."""
    emu = emulator(world, clock_rate=rate, clock_offset_s=offset_s, publish_hz=20.0)
    ros = backend(world, emu, scan_timeout_s=1.0, pose_timeout_s=1.0)
    try:
        ros.reset(world.case.start_pose)
        if rate < 1:
            time.sleep(2.6)  # let the 50-message caches fill (2.5 s at 20 Hz): the old bound then ran ahead most
        for _ in range(2):
            refused = ros.move_to(cell_pose(world, 0, -1))  # west of the start: off the field
            assert refused.outcome == "off_field"
            assert refused.robot_s < 0.5, refused.robot_s  # one scan period (0.05 s) plus a loaded machine; not 1 s
            before = emu.robot_clock()
            moved = ros.move_to(cell_pose(world, 0, 1))
            assert moved.reached and moved.outcome == "reached"
            assert moved.scan.stamp > before  # stamped on the robot clock after the goal was sent
            assert ros.move_to(cell_pose(world, 0, 0)).reached
    finally:
        ros.close()
        emu.stop()


# ------------------------------------------------------------------------------------- 6: reconnection
def test_reconnect_comes_as_soon_as_the_bridge_is_back(world: World, emu: RobotEmulator) -> None:
    """Each attempt fails fast: roslibpy's Ros.run(timeout) blocked for connect_timeout_s while twisted retried on
    its own schedule (after about 1 s, 3.7 s, 11 s), so a bridge back after 1.5 s was found only after 3.7 s."""
    ros = backend(world, emu, connect_timeout_s=5.0, reconnect_max_s=0.2, reconnect_budget_s=8.0)
    try:
        ros.reset(world.case.start_pose)
        down_s = 1.5
        emu.drop_connections(down_s)
        assert wait_until(lambda: not ros.link.connected)
        took = ros.link.reconnect("test drop")
        # one back-off step (0.2 s) after its return, plus slack for a loaded machine: well before the 3.7 s at
        # which twisted's own schedule found it
        assert down_s - 0.2 <= took < down_s + 0.2 + 1.3, took
    finally:
        ros.close()


def wait_until(condition, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


# ------------------------------------------------------------------------------------- 7: bridges and types
def test_nav2_on_a_bridge_without_ros2_actions_fails_at_once_naming_the_cause(world: World) -> None:
    emu = emulator(world, bridge="ros1")
    began = time.monotonic()
    try:
        with pytest.raises(RobotUnavailable) as refused:
            ros1_types = {"scan_type": "sensor_msgs/LaserScan", "pose_type": "geometry_msgs/PoseWithCovarianceStamped"}
            backend(world, emu, "ros_nav2", connect_timeout_s=10.0, **ros1_types)
    finally:
        emu.stop()
    message = str(refused.value)
    assert "this is a ROS 1 bridge (rosapi lists ROS 1 types" in message and "use backend=ros" in message
    assert time.monotonic() - began < 5.0  # at once: not the 10 s wait for a server that cannot come


def test_a_ros1_actionlib_server_named_like_nav2s_action_is_not_taken_for_it(world: World) -> None:
    """rosapi 0.11's guessed action_servers list would name it (its goals would be ignored); its topic types say
    it is an actionlib server."""
    topics = EmulatorTopics(ros1_actions={"/navigate_to_pose": "target_pose"},
                            action_types={"/navigate_to_pose": "move_base_msgs/MoveBaseAction"})  # fmt: skip
    emu = emulator(world, bridge="ros1", topics=topics)
    try:
        with pytest.raises(RobotUnavailable, match=r"/navigate_to_pose there is a ROS 1 actionlib server"):
            backend(world, emu, "ros_nav2", scan_type="sensor_msgs/LaserScan",
                    pose_type="geometry_msgs/PoseWithCovarianceStamped")  # fmt: skip
    finally:
        emu.stop()


def test_the_ros1_emulator_answers_action_servers_as_rosapi_0_11_guesses(world: World) -> None:
    """From topic names alone, the last server found listed again after each top-level topic that follows it."""
    from sim2real.robots.ros import rosapi
    from sim2real.robots.ros.link import Backoff, RosbridgeLink

    emu = emulator(world, bridge="ros1")
    link = RosbridgeLink("127.0.0.1", emu.port, 2.0, Backoff(0.1, 2.0, 0.2, 1.0))
    try:
        link.connect()
        reply = rosapi.call(link, "/rosapi/action_servers", 2.0)
    finally:
        link.close()
        emu.stop()
    assert reply is not None and reply.ok
    servers = reply.values["action_servers"]
    assert servers[0] == "/global_planner_node_action" and servers.count("/move_base") >= 3


def test_nav2_action_server_missing_is_named(world: World) -> None:
    emu = emulator(world, bridge="ros2", topics=EmulatorTopics(ros2_actions={}))
    try:
        with pytest.raises(
            RobotUnavailable, match=r"no action server /navigate_to_pose \(the bridge lists ROS 2 actions \[\]\)"
        ):
            backend(world, emu, "ros_nav2", connect_timeout_s=0.5)
    finally:
        emu.stop()


def test_nav2_with_another_action_type_is_refused_at_once(world: World) -> None:
    emu = emulator(world, bridge="ros2")
    try:
        with pytest.raises(RobotUnavailable, match=r"backend.action_type = nav2_msgs/action/NavigateThroughPoses, but"):
            backend(world, emu, "ros_nav2", action_type="nav2_msgs/action/NavigateThroughPoses")
    finally:
        emu.stop()


def test_a_bridge_refusing_the_goal_stops_with_its_words(world: World) -> None:
    """rosbridge 2.x answers a goal it cannot send with result false and its error: that text reaches the user
    (it used to be dropped: every move waited goal_timeout_s and failed, and the run exited 0). Here Nav2's action
    server goes away after the check."""
    emu = emulator(world, bridge="ros2")
    ros = backend(world, emu, "ros_nav2")
    try:
        emu.topics.ros2_actions = {}
        with pytest.raises(RobotUnavailable, match="No action server available"):
            ros.move_to(cell_pose(world, 0, 1))
    finally:
        ros.close()
        emu.stop()


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"scan_type": "sensor_msgs/msg/LaserScan"}, "backend.scan_type = sensor_msgs/msg/LaserScan is a ROS 2 type"),
        ({"pose_type": "geometry_msgs/PoseStamped"}, "backend.pose_type = geometry_msgs/PoseStamped, but the robot"),
        ({"scan_topic": "/base_scan"}, "the robot publishes no /base_scan"),
    ],
)
def test_topics_and_types_the_ros1_bridge_would_ignore_are_refused_naming_the_key(
    world: World, overrides: dict[str, str], expected: str
) -> None:
    emu = emulator(world, bridge="ros1")
    try:
        with pytest.raises(RobotUnavailable, match=expected):
            backend(world, emu, "ros", **overrides)
    finally:
        emu.stop()


def test_bridge_status_messages_reach_the_user(world: World) -> None:
    """A bridge that reports errors as status ops: what it says is logged and quoted in the error."""
    emu = emulator(world, bridge="ros1", faults=EmulatorFaults(report_errors=True))
    try:
        with pytest.raises(RobotUnavailable) as refused:
            backend(world, emu, "ros", scan_type="sensor_msgs/msg/LaserScan")
    finally:
        emu.stop()
    assert "said: error: subscribe: sensor_msgs/msg/LaserScan is not a valid type string" in str(refused.value)


def test_each_preset_passes_the_check_on_its_own_bridge(world: World) -> None:
    for bridge, preset_name, topics in [
        ("ros1", "ros", EmulatorTopics()),
        ("ros1", "ros_roborts", EmulatorTopics(pose_type="geometry_msgs/PoseStamped")),
        ("ros2", "ros_nav2", EmulatorTopics()),
    ]:
        emu = emulator(world, bridge=bridge, topics=topics)
        ros = backend(world, emu, preset_name)
        try:
            ros.reset(world.case.start_pose)
            assert ros.move_to(cell_pose(world, 0, 1)).reached, (bridge, preset_name)
        finally:
            ros.close()
            emu.stop()


# ------------------------------------------------------------------------------------- 8: scans, goal ids
def test_a_drop_while_waiting_for_the_scan_reconnects_at_once(world: World, emu: RobotEmulator, caplog) -> None:
    ros = backend(world, emu, scan_timeout_s=3.0)
    try:
        ros.reset(world.case.start_pose)
        emu.faults.stop_scans = True

        def drop_then_recover() -> None:
            time.sleep(0.3)
            emu.drop_connections(0.2)
            emu.faults.stop_scans = False

        threading.Thread(target=drop_then_recover, daemon=True).start()
        began = time.monotonic()
        outcome = ros.move_to(cell_pose(world, 0, 1))
        took = time.monotonic() - began
    finally:
        ros.close()
    assert outcome.reached
    assert took < 2.0, took  # not the whole scan_timeout_s (3 s) before noticing the drop
    assert any("dropped while waiting for the scan" in r.getMessage() for r in caplog.records)
    assert not any("resubscribing" in r.getMessage() for r in caplog.records)  # no misleading "no scan" message


def test_goal_ids_are_unique_across_runs_of_one_seed(world: World, emu: RobotEmulator) -> None:
    ids = []
    for _ in range(2):  # two runs seeded alike (the runner seeds python's random)
        random.seed(0)
        ros = backend(world, emu)
        try:
            ros.reset(world.case.start_pose)
            ros.move_to(cell_pose(world, 0, 1))
            ros.move_to(cell_pose(world, 0, 0))
            ids += list(ros.navigator._handles)
        finally:
            ros.close()
    assert len(ids) == len(set(ids)) == 4


# ------------------------------------------------------------------------------------- 9: outcomes
def test_every_kind_of_failed_move_names_its_outcome(world: World, emu: RobotEmulator) -> None:
    ros = backend(world, emu, goal_timeout_s=0.3, reconnect_budget_s=2.0)
    try:
        ros.reset(world.case.start_pose)
        seen = {"off_field": ros.move_to(cell_pose(world, -1, 0))}  # south of the start
        seen["refused"] = ros.move_to(cell_pose(world, 2, 0))  # 2 m away: beyond max_goal_distance_m
        emu.faults.abort_goals = True
        seen["aborted"] = ros.move_to(cell_pose(world, 0, 1))
        emu.faults.abort_goals, emu.faults.hang_goals = False, True
        seen["timeout"] = ros.move_to(cell_pose(world, 0, 1))
        emu.faults.drop_after_goals, emu.faults.down_s = emu.goals_received + 1, 0.2
        seen["disconnected"] = ros.move_to(cell_pose(world, 0, 1))
        emu.faults.hang_goals = False
        seen["reached"] = ros.move_to(cell_pose(world, 0, 1))
        assert ros.move_to(cell_pose(world, 0, 2)).reached
        seen["blocked"] = ros.move_to(cell_pose(world, 0, 3))  # obstacle O1's cell
    finally:
        ros.close()
    assert set(seen) == set(OUTCOMES) - {"nav_failed"}  # nav_failed: the simulators' modelled failure
    for outcome, result in seen.items():
        assert result.outcome == outcome, (outcome, result.message)
        assert result.reached == (outcome == "reached")


# ------------------------------------------------------------------------------------- 10: what an outage logs
def test_an_outage_is_one_log_line_with_its_attempts_and_duration(world: World, emu: RobotEmulator, caplog) -> None:
    """A bridge away for a second used to write a twisted "will retry" line per attempt and per earlier client."""
    ros = backend(world, emu, reconnect_initial_s=0.1, reconnect_factor=1.0, reconnect_max_s=0.1)
    try:
        ros.reset(world.case.start_pose)
        caplog.clear()
        emu.faults.drop_after_goals, emu.faults.down_s = emu.goals_received + 1, 1.0
        outcome = ros.move_to(cell_pose(world, 0, 1))
    finally:
        ros.close()
    assert outcome.outcome in ("disconnected", "reached")  # reached: the fresh pose was at the goal
    back = [r.getMessage() for r in caplog.records if "was back after" in r.getMessage()]
    assert len(back) == 1 and re.search(r"was back after 1\.\d s \(\d+ attempts\)", back[0]), back
    assert not [r for r in caplog.records if r.name.startswith(("twisted", "roslibpy"))]


def test_a_port_that_answers_garbage_is_one_line_not_a_traceback(world: World, capfd, caplog) -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()

        def answer_garbage() -> None:
            with contextlib.suppress(OSError):
                client, _ = server.accept()
                with client:
                    client.recv(4096)
                    client.sendall(b"HTTP/1.1 101 \xff\xfe\x80\r\nX: \xff\r\n\r\n" + b"\x81\x05hello")
                    time.sleep(1.0)

        threading.Thread(target=answer_garbage, daemon=True).start()
        values = {**preset("backend", "ros"), "port": server.getsockname()[1], **FAST}
        with pytest.raises(RobotUnavailable, match=r"not the rosbridge protocol \(UnicodeDecodeError"):
            RosBackend(build_params(RosParams, values, "backend"), world)
    printed = capfd.readouterr()
    assert "Traceback" not in printed.out + printed.err and "Unhandled Error" not in printed.out + printed.err
    assert sum("not the rosbridge protocol" in r.getMessage() for r in caplog.records) <= 1
