"""The real-robot backend: navigation goals, localisation and LiDAR through rosbridge (roslibpy), faults survived.

Per iteration: refuse goals off the field, in blocked cells or too far away (the robot stays; fresh sensor data
is still read); otherwise send the goal cell's centre (map frame, with a yaw) to the navigation stack, wait under
``goal_timeout_s`` (the stacks have no timeout of their own), cancel on timeout, retry per ``goal_retries``; then
read the first usable LaserScan stamped after the goal finished (plus ``settle_s``) and a pose stamped after the
goal was sent. ``robot_s`` is measured with ``time.monotonic``. No outcome ever carries sensor data from before the
move: scans must be stamped after the finish (the ROS 1 result's stamp, else the newest stamp that had arrived when
the result did) and newer than every scan that had arrived before the goal was sent. Robot-clock bounds come from
message stamps alone (the newest stamp seen is a lower bound of the robot clock now, whatever its rate or offset),
so a simulation whose ``/clock`` runs slower or faster than real time works the same.

Before the first move the bridge is checked through rosapi: the scan and pose topics and the action's topics must
exist with the configured types, so that a wrong type or a bridge without ROS 2 actions is an error naming the
key, not a silent wait. Then the LiDAR mount is checked (``backend.check_mount``): the first scans must fit the map
at the localised pose (:mod:`sim2real.robots.ros.mount`).

A dropped rosbridge connection is replaced (bounded back-off, resubscription; the goal is cancelled and the move
counts as failed); past ``reconnect_budget_s``, missing scans or poses, :class:`RobotUnavailable` is raised and the
runner keeps the finished episodes for ``resume=``. Any exception, Ctrl-C included, cancels the active goal.
Poses in and out are in the field (arena) frame; the robot's map frame is the field frame + ``map_offset``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from sim2real.core.errors import ConfigError
from sim2real.core.types import Pose2D, Scan
from sim2real.robots.base import MoveOutcome, Outcome, RobotUnavailable
from sim2real.robots.ros import messages as m
from sim2real.robots.ros import rosapi
from sim2real.robots.ros.link import Backoff, Received, RosbridgeLink, TopicCache
from sim2real.robots.ros.mount import fit_mount, mount_problem
from sim2real.robots.ros.navigation import GoalHandle, LinkLost, make_navigator
from sim2real.robots.ros.params import RosParams
from sim2real.world.build import World

__all__ = ["RosBackend", "RosParams"]

LOG = logging.getLogger(__name__)
#: connection drops survived within one wait for sensor data before the robot counts as unavailable
MAX_DROPS_PER_WAIT = 5
#: scans the LiDAR mount check compares with the map
MOUNT_CHECK_SCANS = 3


@dataclass(frozen=True)
class Drive:
    """What one attempt to reach a goal did.

    Attributes:
        reached: the navigation stack reports success.
        message: why not.
        sent_stamp: robot-clock lower bound of when the goal was sent (poses must be newer when moved).
        finish_stamp: robot-clock lower bound of when it finished (scans must be newer).
        scan_floor: stamp of the newest scan that had arrived before the goal was sent.
        moved: a goal was sent (False for a refused goal).
        outcome: reached, aborted, timeout or disconnected (refusals never drive).
    """

    reached: bool
    message: str
    sent_stamp: float
    finish_stamp: float
    scan_floor: float
    moved: bool = True
    outcome: Outcome = "reached"


class RosBackend:
    """A robot (or Gazebo) behind rosbridge_server; see the module docstring."""

    real_time_factor = 1.0
    measures_time = True

    def __init__(self, params: RosParams, world: World) -> None:
        self.params, self.world = params, world
        p = params
        backoff = Backoff(p.reconnect_initial_s, p.reconnect_factor, p.reconnect_max_s, p.reconnect_budget_s)
        self.link = RosbridgeLink(params.host, params.port, params.connect_timeout_s, backoff)
        self.scans = TopicCache(keep=50, parse=m.parse_laser_scan)
        self.poses = TopicCache(keep=50, parse=m.parse_pose)
        self.link.subscribe(params.scan_topic, params.scan_type, self.scans.add)
        self.link.subscribe(params.pose_topic, params.pose_type, self.poses.add)
        self.navigator = make_navigator(self.link, params)
        self._active: GoalHandle | None = None
        self._closed = False
        self.link.connect()
        try:
            self._check_bridge()
            if params.check_mount:
                self._check_mount()
        except BaseException:  # a refusal, a stop signal: no connection is left open
            self.link.close()
            raise

    def _check_mount(self) -> None:
        """The first scans must fit the map at the localised pose with the configured LiDAR mount.

        Raises:
            ConfigError: ``backend.lidar.mount_*`` do not fit (the message names the best-fitting mount).
            RobotUnavailable: the scans fit the map with no mount (the robot is not where it is localised).
        """
        p = self.params
        pose_item = self.poses.wait_for(lambda i: i.value is not None, p.pose_timeout_s, abort=self._link_down)
        if pose_item is None:  # the run's own sensing reports a missing localisation, with its details
            LOG.warning("the LiDAR mount is not checked: no pose on %s yet", p.pose_topic)
            return
        pose = m.map_to_field(pose_item.value[0], p.map_offset)
        deadline = time.monotonic() + p.scan_timeout_s
        scans: list[Scan] = []
        while len(scans) < MOUNT_CHECK_SCANS and time.monotonic() < deadline:
            usable = [i.value for i in self.scans.items() if i.value is not None]
            scans = [s for s in usable if m.valid_fraction(s) >= p.min_valid_ranges][-MOUNT_CHECK_SCANS:]
            time.sleep(0.02)
        if not scans:  # the run's own sensing reports a missing or blind LiDAR, with its details
            LOG.warning("the LiDAR mount is not checked: no usable scan on %s yet", p.scan_topic)
            return
        found = fit_mount(scans, pose, self.world.arena, p.lidar)
        if not found.passes:
            raise (ConfigError if found.another_mount_fits else RobotUnavailable)(mount_problem(found, p.lidar))
        LOG.info("LiDAR mount checked: %.0f%% of %d beams land on the map's walls", 100 * found.configured,
                 found.beams)  # fmt: skip

    def _check_bridge(self) -> None:
        """Compare what the bridge serves with the configuration, then wait for the action server.

        Raises:
            RobotUnavailable: a topic is missing or has another type, or the action server is not there; the
                message names the key and quotes the bridge.
        """
        p = self.params
        listed = rosapi.topic_types(self.link, min(p.connect_timeout_s, 3.0))
        if listed is None:
            LOG.info("%s: rosapi did not answer %s; topics and types are not checked", self.link.where,
                     rosapi.TOPICS_SERVICE)  # fmt: skip
        else:
            wanted = [("backend.scan_type", p.scan_type, p.scan_topic)]
            wanted.append(("backend.pose_type", p.pose_type, p.pose_topic))
            if not p.ros2:
                status_type = "actionlib_msgs/GoalStatusArray"
                wanted.append(("backend.action_name", status_type, f"{p.action_name}/status"))
            for key, type_name, topic in wanted:
                if why := rosapi.type_mismatch(key, type_name, topic, listed):
                    raise RobotUnavailable(f"{why} ({self.link.where}){self.link.bridge_said()}")
        if why := self.navigator.wait_for_server(p.connect_timeout_s):
            raise RobotUnavailable(
                f"no navigation action server {p.action_name} ({p.action_type}) behind {self.link.where}: {why}"
                f"{self.link.bridge_said()}"
            )

    # ----------------------------------------------------------------------------------------- Backend protocol
    def reset(self, start: Pose2D, seed: int | None = None) -> MoveOutcome:
        """Drive the robot to ``start`` (field frame) unless it is already there; the time is reset time."""
        began = time.monotonic()
        self.link.ensure_connected()
        here = self._current_pose()
        if math.hypot(here.x - start.x, here.y - start.y) <= self.params.reset_tolerance_m:
            scan, pose = self._sense(self._stay(), "reset")
            return MoveOutcome(scan, pose, time.monotonic() - began, True, "", outcome="reached")
        drive = self._drive_with_retries(start, self.params.reset_timeout_s, self.params.reset_retries)
        scan, pose = self._sense(drive, "reset")
        if not drive.reached and math.hypot(pose.x - start.x, pose.y - start.y) > self.params.reset_tolerance_m:
            raise RobotUnavailable(
                f"could not drive the robot to the start ({start.x:.2f}, {start.y:.2f}) m: {drive.message}. "
                "Place it there (or clear its way)"
            )
        return MoveOutcome(scan, pose, time.monotonic() - began, True, drive.message, outcome="reached")

    def move_to(self, goal: Pose2D) -> MoveOutcome:
        """One iteration: drive to ``goal`` (field frame) or refuse it, then sense; ``robot_s`` is measured."""
        began = time.monotonic()
        self.link.ensure_connected()
        here = self._current_pose()
        refusal = self._refusal(goal, here)
        if refusal is not None:
            outcome, why = refusal
            scan, pose = self._sense(self._stay(), "refused goal")
            return MoveOutcome(scan, pose, time.monotonic() - began, False, why, outcome=outcome)
        target = Pose2D(goal.x, goal.y, self._goal_yaw(goal, here))
        drive = self._drive_with_retries(target, self.params.goal_timeout_s, self.params.goal_retries)
        scan, pose = self._sense(drive, "move")
        outcome, message = drive.outcome, drive.message
        if outcome != "reached" and math.hypot(pose.x - goal.x, pose.y - goal.y) <= self.params.reset_tolerance_m:
            outcome = "reached"
            message += f"; the robot is within {self.params.reset_tolerance_m} m of the goal: counted as reached"
        reached = outcome == "reached"
        return MoveOutcome(scan, pose, time.monotonic() - began, reached, message, outcome=outcome)

    def close(self) -> None:
        """Cancel any active goal and close the connection (idempotent)."""
        if self._closed:
            return
        self._closed = True
        active, self._active = self._active, None
        if active is not None and not active.done.is_set():
            self._cancel_quietly(active)
        self.link.close()

    # ----------------------------------------------------------------------------------------- driving
    def _drive_with_retries(self, target: Pose2D, timeout_s: float, retries: int) -> Drive:
        messages: list[str] = []
        for attempt in range(1 + retries):
            drive = self._drive(target, timeout_s)
            if drive.reached:
                break
            messages.append(f"attempt {attempt + 1}: {drive.message}")
            self.link.ensure_connected()
        note = "; ".join(messages)
        return Drive(drive.reached, note, drive.sent_stamp, drive.finish_stamp, drive.scan_floor, True, drive.outcome)

    def _drive(self, target: Pose2D, timeout_s: float) -> Drive:
        """Send one goal (field-frame ``target``) and wait for it under ``timeout_s``."""
        p = self.params
        msg = m.pose_stamped_msg(m.field_to_map(target, p.map_offset), p.map_frame, 0.0, p.ros2)
        sent, floor = self._robot_now(), self._newest_scan_stamp()
        handle = self.navigator.send(msg)
        self._active = handle
        try:
            result = self.navigator.wait(handle, timeout_s)
        except LinkLost as err:
            self._active = None
            try:
                took = self.link.reconnect(str(err))
            except RobotUnavailable as lost:
                raise RobotUnavailable(
                    f"{lost} (goal {handle.goal_id} could not be cancelled: stop the robot)"
                ) from err
            self._cancel_quietly(handle)
            why = f"the rosbridge connection dropped during the move; reconnected after {took:.1f} s, goal cancelled"
            return Drive(False, why, sent, self._robot_now(), floor, outcome="disconnected")
        except BaseException:
            self._active = None
            self._cancel_quietly(handle)
            raise
        self._active = None
        if result is None:
            self._cancel_and_wait(handle)
            why = f"goal timed out after {timeout_s} s and was cancelled"
            return Drive(False, why, sent, self._robot_now(), floor, outcome="timeout")
        if result.bridge_refused:  # the navigation stack never saw the goal: every later goal would fail alike
            raise RobotUnavailable(
                f"{self.link.where} could not send the goal to {p.action_name} ({p.action_type}): "
                f"{result.text or result.status}{self.link.bridge_said()}"
            )
        finish = max(result.stamp or 0.0, self._robot_now())
        if result.succeeded:
            return Drive(True, "", sent, finish, floor)
        text = f": {result.text}" if result.text else ""
        why = f"navigation ended with status {result.status}{text}"
        return Drive(False, why, sent, finish, floor, outcome="aborted")

    def _cancel_and_wait(self, handle: GoalHandle) -> None:
        self._cancel_quietly(handle)
        try:
            confirmed = self.navigator.wait(handle, self.params.cancel_timeout_s)
        except LinkLost:
            confirmed = None
        if confirmed is None:
            LOG.warning("the navigation stack did not confirm the cancel of goal %s", handle.goal_id)

    def _cancel_quietly(self, handle: GoalHandle) -> None:
        try:
            if self.link.connected:
                self.navigator.cancel(handle)
        except Exception as err:  # cancelling is best effort on a failing connection
            LOG.error("could not cancel goal %s: %r", handle.goal_id, err)

    def _stay(self) -> Drive:
        now = self._robot_now()
        return Drive(False, "", now, now, self._newest_scan_stamp(), moved=False)

    # ----------------------------------------------------------------------------------------- goals
    def _refusal(self, goal: Pose2D, here: Pose2D) -> tuple[Outcome, str] | None:
        """Why ``goal`` must not be sent (None: it may): off_field, blocked or refused (too far), and a message."""
        grid, p = self.world.grid, self.params
        cell = grid.cell_of(goal.x, goal.y)
        where = f"goal ({goal.x:.2f}, {goal.y:.2f}) m"
        if not bool(self.world.arena.in_field(goal.x, goal.y)) or not grid.in_grid(cell):
            return "off_field", f"{where} is outside the field: refused, the robot stays"
        if p.refuse_blocked_cells and not grid.is_free(cell):
            return "blocked", f"{where} is in blocked cell {cell} (obstacle or enemy): refused, the robot stays"
        distance = math.hypot(goal.x - here.x, goal.y - here.y)
        if distance > p.max_goal_distance_m:
            return "refused", (
                f"{where} is {distance:.2f} m from the robot's estimated position, beyond "
                f"backend.max_goal_distance_m = {p.max_goal_distance_m}: refused, the robot stays"
            )
        return None

    def _goal_yaw(self, goal: Pose2D, here: Pose2D) -> float:
        if self.params.goal_yaw == "keep":
            return here.yaw
        if self.params.goal_yaw == "travel":
            return math.atan2(goal.y - here.y, goal.x - here.x)
        return goal.yaw

    # ----------------------------------------------------------------------------------------- sensing
    def _robot_now(self) -> float:
        """A lower bound of the robot clock now: the newest stamp received (0 before any).

        Every stamp was taken before it arrived, so the newest one is a lower bound whatever the robot clock's
        offset or rate (a slow Gazebo ``/clock`` included); it trails the robot clock by at most one message
        period. Extrapolating with the local clock would run ahead of a clock slower than real time.
        """
        return max((i.stamp for i in self.scans.items() + self.poses.items() if i.stamp > 0), default=0.0)

    def _newest_scan_stamp(self) -> float:
        return max((i.stamp for i in self.scans.items()), default=0.0)

    def _sense(self, drive: Drive, what: str) -> tuple[Scan, Pose2D]:
        """The first usable scan stamped after the drive finished, and a pose stamped after it began."""
        p = self.params
        settle = p.settle_s if drive.moved else 0.0
        if settle:
            time.sleep(settle)
        threshold = drive.finish_stamp + settle

        def fresh_scan(item: Received) -> bool:  # strictly newer: the bounds are stamps of messages already seen
            ok = item.value is not None and item.stamp > drive.scan_floor and item.stamp > threshold
            return ok and m.valid_fraction(item.value) >= p.min_valid_ranges

        def pose_since(stamp: float) -> Callable[[Received], bool]:
            def accept(item: Received) -> bool:
                in_map = item.value is not None and item.value[2] in ("", p.map_frame)
                return in_map and (item.stamp > stamp or not drive.moved)

            return accept

        scan_item = self._wait_or_resubscribe(self.scans, fresh_scan, p.scan_timeout_s, f"scan after the {what}")
        if scan_item is None:
            report = f"{self._scan_report()}{self.link.bridge_said()}"
            raise RobotUnavailable(f"no usable LaserScan on {p.scan_topic} after the {what}: {report}")
        pose_item = self.poses.wait_for(
            pose_since(drive.finish_stamp), p.pose_after_finish_s if drive.moved else 0, abort=self._link_down
        )
        if pose_item is None:  # a localiser that publishes only while moving: its last pose of this move
            pose_item = self._wait_or_resubscribe(
                self.poses, pose_since(drive.sent_stamp), p.pose_timeout_s, f"pose after the {what}"
            )
        if pose_item is None:
            raise RobotUnavailable(
                f"no pose on {p.pose_topic} ({p.pose_type}, frame {p.map_frame!r}) stamped after the {what} began "
                f"within {p.pose_timeout_s} s (twice, resubscribed in between): is localisation running?"
                f"{self.link.bridge_said()}"
            )
        return scan_item.value, m.map_to_field(pose_item.value[0], p.map_offset)

    def _current_pose(self) -> Pose2D:
        """The newest pose (field frame), waiting for one if none has arrived yet."""
        p = self.params
        item = self._wait_or_resubscribe(self.poses, lambda i: i.value is not None, p.pose_timeout_s, "pose")
        if item is None:
            raise RobotUnavailable(
                f"no pose on {p.pose_topic} ({p.pose_type}) within {p.pose_timeout_s} s (twice, resubscribed in "
                f"between): is localisation (amcl) running and publishing in the map frame?{self.link.bridge_said()}"
            )
        return m.map_to_field(item.value[0], p.map_offset)

    def _link_down(self) -> bool:
        return not self.link.connected

    def _wait_or_resubscribe(self, cache: TopicCache, accept, timeout_s: float, what: str) -> Received | None:
        """Wait; on silence resubscribe once (subscriptions die after Wi-Fi drops) and wait again. A dropped
        connection ends a wait at once: reconnect (bounded by the reconnect budget) and wait afresh.

        Raises:
            RobotUnavailable: the connection does not come back, or drops more than MAX_DROPS_PER_WAIT times.
        """
        resubscribed, drops = False, 0
        while True:
            item = cache.wait_for(accept, timeout_s, abort=self._link_down)
            if item is not None:
                return item
            if self._link_down():
                drops += 1
                if drops > MAX_DROPS_PER_WAIT:
                    raise RobotUnavailable(f"the rosbridge connection dropped {drops} times waiting for the {what}")
                self.link.reconnect(f"the rosbridge connection dropped while waiting for the {what}")
                continue
            if resubscribed:
                return None
            LOG.warning("no %s within %.1f s: resubscribing", what, timeout_s)
            self.link.reconnect(f"no {what} within {timeout_s} s")
            resubscribed = True

    def _scan_report(self) -> str:
        items = self.scans.items()
        if not items:
            return f"no scan arrived within {self.params.scan_timeout_s} s (twice): is the LiDAR driver running?"
        last = items[-1]
        age = time.time() - last.arrived_wall
        valid = m.valid_fraction(last.value) if last.value is not None else 0.0
        return (
            f"{len(items)} recent scans, the last one arrived {age:.1f} s ago, stamped {last.stamp:.3f} "
            f"(robot clock now about {self._robot_now():.3f}), {valid:.0%} valid beams "
            f"(backend.min_valid_ranges = {self.params.min_valid_ranges}): the scans are stale or the LiDAR is blind"
        )
