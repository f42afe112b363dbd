"""A rosbridge v2 protocol server (JSON over WebSocket) on loopback, backed by the simulator: the robot emulator.

It serves what :class:`~sim2real.robots.ros.backend.RosBackend` uses on a real robot:

* topics ``/amcl_pose`` (PoseWithCovarianceStamped or PoseStamped, by the type the client subscribes with) and
  ``/scan`` (LaserScan, NaN ranges as JSON null), map frame, stamped with the emulator's wall clock;
* ROS 1 actionlib over topics (``<action>/goal``, ``/cancel``, ``/status``, ``/feedback``, ``/result``) for
  ``/move_base`` and the RoboRTS ``/global_planner_node_action`` (its feedback carries a path; goals forwarded to
  ``/local_planner_node_action`` are counted);
* ROS 2 actions through rosbridge 2.x ops (``send_action_goal``, ``cancel_action_goal``, ``action_feedback``,
  ``action_result``) for Nav2's ``/navigate_to_pose``.

* rosapi's ``/rosapi/topics`` (topic names and types; on ROS 2 with the actions' hidden ``<action>/_action/*``
  topics) and ``/rosapi/action_servers``: on ROS 2 the action servers, on ROS 1 what rosapi 0.11 guesses from the
  topic names (:func:`rosapi_ros1_action_servers`: any namespace with the five actionlib topics, listed again after
  every top-level topic that follows it).

A client subscribing with a ROS 2 type name (``pkg/msg/Type``) gets ROS 2 stamps (``sec``, ``nanosec``).
``bridge`` picks which rosbridge it is: ``any`` (the default) serves every interface above and takes any type
spelling; ``ros1`` is rosbridge 0.11 on ROS 1 (no ROS 2 action ops: "Unknown operation: send_action_goal"; ROS 2
type names are "not a valid type string"); ``ros2`` is rosbridge >= 2.0 on ROS 2 (no ROS 1 actionlib topics). A
subscription with a wrong type gets nothing, as on rosbridge (with ``faults.report_errors``, a ``status`` message).
Fault switches: :class:`~sim2real.apps.emulator.faults.EmulatorFaults`. Moves take the simulator's robot-clock
time divided by ``time_scale`` (1000 makes a 6 s move take 6 ms). Stamps follow the robot clock ``clock_offset_s`` +
``clock_rate`` x the time since the start (from the wall clock): ``clock_rate`` 0.5 is a Gazebo ``/clock`` at half
real time. The server runs an asyncio loop in its own thread, independent of roslibpy's twisted reactor, and binds
loopback addresses only.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.robot import EmulatedRobot, PlannedMove
from sim2real.core.types import Pose2D
from sim2real.robots.ros import messages as m
from sim2real.robots.sim import SimParams
from sim2real.world.build import World

LOG = logging.getLogger(__name__)
LOOPBACK = ("127.0.0.1", "localhost", "::1")
BRIDGES = ("any", "ros1", "ros2")


@dataclass
class EmulatorTopics:
    """Names the emulator serves (the defaults of conf/backend/ros*.yaml)."""

    pose_topic: str = "/amcl_pose"
    scan_topic: str = "/scan"
    map_frame: str = "map"
    laser_frame: str = "base_laser_link"
    #: ROS 1 action name -> the goal's PoseStamped field.
    ros1_actions: dict[str, str] = field(
        default_factory=lambda: {"/move_base": "target_pose", "/global_planner_node_action": "goal"}
    )
    #: ROS 2 action name -> the goal's PoseStamped field.
    ros2_actions: dict[str, str] = field(default_factory=lambda: {"/navigate_to_pose": "pose"})
    local_planner_action: str = "/local_planner_node_action"
    #: the pose topic's type, ROS 1 spelling (on bridge ``any`` a subscriber gets the type it asks for)
    pose_type: str = "geometry_msgs/PoseWithCovarianceStamped"
    #: action name -> its type, ROS 1 spelling for ROS 1 actions
    action_types: dict[str, str] = field(
        default_factory=lambda: {
            "/move_base": "move_base_msgs/MoveBaseAction",
            "/global_planner_node_action": "roborts_msgs/GlobalPlannerAction",
            "/navigate_to_pose": "nav2_msgs/action/NavigateToPose",
        }
    )


@dataclass
class _Goal:
    goal_id: str
    action: str
    ros2: bool
    client: _Client | None
    target: Pose2D  # field frame
    status: int = m.PENDING
    finished_at: float = 0.0
    cancel: asyncio.Event = field(default_factory=asyncio.Event)


class _Client:
    """One WebSocket connection: its subscriptions and an ordered, delayed send queue."""

    def __init__(self, conn: ServerConnection) -> None:
        self.conn = conn
        self.subscriptions: dict[str, str] = {}  # topic -> message type
        self.queue: asyncio.Queue[tuple[float, str]] = asyncio.Queue()

    async def send_loop(self) -> None:
        while True:
            due, text = await self.queue.get()
            delay = due - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            await self.conn.send(text)


class RobotEmulator:
    """The emulator; ``start()`` it (or use it as a context manager), read ``port``, ``stop()`` it.

    Attributes:
        faults: the live fault switches.
        goals_received, cancels_received, forwarded_paths, connections: counters for tests and logs.
    """

    def __init__(
        self,
        world: World,
        sim_params: SimParams | None = None,
        faults: EmulatorFaults | None = None,
        host: str = "127.0.0.1",
        port: int = 0,
        time_scale: float = 1.0,
        map_offset: tuple[float, float] = (0.10, 0.10),
        publish_hz: float = 20.0,
        seed: int = 0,
        topics: EmulatorTopics | None = None,
        bridge: str = "any",
        clock_rate: float = 1.0,
        clock_offset_s: float = 0.0,
    ) -> None:
        if host not in LOOPBACK:
            raise ValueError(f"emulator host = {host!r}: the emulator binds loopback addresses only {LOOPBACK}")
        if not (time_scale > 0 and publish_hz > 0 and clock_rate > 0):
            raise ValueError(
                f"emulator time_scale = {time_scale}, publish_hz = {publish_hz} and clock_rate = {clock_rate} must "
                "be positive"
            )
        if bridge not in BRIDGES:
            raise ValueError(f"emulator bridge = {bridge!r} must be one of {BRIDGES}")
        if not math.isfinite(clock_offset_s):
            raise ValueError(f"emulator clock_offset_s = {clock_offset_s} must be finite")
        self.bridge = bridge
        self.clock_rate, self.clock_offset_s = float(clock_rate), float(clock_offset_s)
        self._clock_start = time.time()
        self.robot = EmulatedRobot(world, sim_params or SimParams(), seed)
        self.faults = faults or EmulatorFaults()
        self.host, self.port = host, port
        self.time_scale = time_scale
        self.map_offset = (float(map_offset[0]), float(map_offset[1]))
        self.publish_period = 1.0 / publish_hz
        self.topics = topics or EmulatorTopics()
        self.goals_received = 0
        self.cancels_received = 0
        self.forwarded_paths = 0
        self.connections = 0
        self._goals: dict[str, _Goal] = {}
        self._clients: set[_Client] = set()
        self._down_until = 0.0
        self._stale_stamp: float | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    # ----------------------------------------------------------------------------------------- lifecycle
    def start(self, timeout_s: float = 5.0) -> RobotEmulator:
        """Start serving in a background thread; returns once the port is bound."""
        self._thread = threading.Thread(target=self._run, name="sim2real-emulator", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise TimeoutError(f"the emulator did not start within {timeout_s} s")
        if self._error is not None:
            raise RuntimeError(f"the emulator failed to start: {self._error}") from self._error
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        """Close every connection and stop the server thread (bounded by ``timeout_s``)."""
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            with contextlib.suppress(RuntimeError):
                self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)

    def serve_forever(self) -> None:
        """Block the calling thread until interrupted (the console script); starts the server if needed."""
        if self._thread is None:
            self.start()
        try:
            while self._thread is not None and self._thread.is_alive():
                self._thread.join(0.5)
        finally:
            self.stop()

    def active_goals(self) -> list[str]:
        """Ids of the goals the navigation stack is working on now (pending or active)."""
        return [g.goal_id for g in list(self._goals.values()) if g.status in (m.PENDING, m.ACTIVE)]

    def drop_connections(self, down_s: float = 0.0) -> None:
        """Cut every client connection now (as a Wi-Fi drop does) and refuse new ones for ``down_s`` seconds."""
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._drop, down_s)

    def bring_back(self) -> None:
        """Accept connections again after a drop (rosbridge restarted)."""
        self.faults.drop_after_goals = 0
        self._down_until = 0.0

    def __enter__(self) -> RobotEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def robot_clock(self) -> float:
        """The robot clock now (what stamps say), seconds."""
        now = time.time()
        return self._clock_start + self.clock_offset_s + self.clock_rate * (now - self._clock_start)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as err:  # reported through start()
            self._error = err
            self._ready.set()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with serve(
            self._serve_client,
            self.host,
            self.port,
            process_request=self._admit,
            compression=None,
            close_timeout=1.0,
            ping_interval=None,
            max_size=None,
        ) as server:
            self.port = int(next(iter(server.sockets)).getsockname()[1])
            ticker = asyncio.create_task(self._tick_loop())
            self._ready.set()
            await self._stop.wait()
            ticker.cancel()
            for goal in self._goals.values():
                goal.cancel.set()
            for client in list(self._clients):
                client.conn.transport.abort()

    def _admit(self, conn: ServerConnection, request: Any) -> Any:
        if time.monotonic() < self._down_until:
            return conn.respond(503, "rosbridge is down (emulated fault)\n")
        return None

    def _drop(self, down_s: float) -> None:
        self._down_until = time.monotonic() + down_s
        for client in list(self._clients):
            client.conn.transport.abort()

    # ----------------------------------------------------------------------------------------- protocol
    async def _serve_client(self, conn: ServerConnection) -> None:
        client = _Client(conn)
        self._clients.add(client)
        self.connections += 1
        sender = asyncio.create_task(client.send_loop())
        try:
            async for raw in conn:
                self._handle(client, json.loads(raw))
        except (ConnectionClosed, json.JSONDecodeError) as err:
            LOG.debug("client connection ended: %s", err)
        finally:
            self._clients.discard(client)
            sender.cancel()

    def _handle(self, client: _Client, msg: Mapping[str, Any]) -> None:
        op = msg.get("op")
        if op in ("send_action_goal", "cancel_action_goal") and self.bridge == "ros1":
            allowed = ["advertise", "unadvertise", "publish", "subscribe", "unsubscribe", "call_service"]
            self._protocol_error(client, f"Unknown operation: {op}.  Allowed operations: {allowed}", msg.get("id"))
        elif op == "subscribe":
            topic, type_name = str(msg["topic"]), str(msg.get("type", ""))
            if why := self._subscription_error(topic, type_name):
                self._protocol_error(client, f"subscribe: {why}", msg.get("id"))
            else:
                client.subscriptions[topic] = type_name
        elif op == "unsubscribe":
            client.subscriptions.pop(str(msg["topic"]), None)
        elif op == "publish":
            self._on_publish(str(msg["topic"]), msg.get("msg", {}))
        elif op == "send_action_goal":
            self._on_ros2_goal(client, msg)
        elif op == "cancel_action_goal":
            self._cancel(str(msg.get("id", "")))
        elif op == "call_service":
            ok, values = self._rosapi(client, str(msg.get("service", "")))
            reply = {"op": "service_response", "id": msg.get("id"), "service": msg.get("service"), "result": ok}
            self._send(client, {**reply, "values": values})
        # advertise, unadvertise, set_level, auth: nothing to do

    def _protocol_error(self, client: _Client, text: str, request_id: Any) -> None:
        """A protocol error: logged, as rosbridge_suite does; also sent as a ``status`` op with report_errors."""
        LOG.info("[client] [id: %s] %s", request_id, text)
        if self.faults.report_errors:
            self._send(client, {"op": "status", "level": "error", "msg": text, "id": request_id})

    # ----------------------------------------------------------------------------------------- rosapi, types
    def _listed_topics(self, client: _Client | None = None) -> dict[str, str]:
        """Topic -> type, ROS 1 spelling (``pkg/Name``), of what this robot publishes and serves."""
        t = self.topics
        topics = {t.scan_topic: "sensor_msgs/LaserScan", t.pose_topic: _plain(t.pose_type)}
        if self.bridge != "ros2":
            for action in t.ros1_actions:
                action_type = _plain(t.action_types.get(action, ""))
                topics |= {
                    f"{action}/goal": f"{action_type}Goal",
                    f"{action}/cancel": "actionlib_msgs/GoalID",
                    f"{action}/status": "actionlib_msgs/GoalStatusArray",
                    f"{action}/feedback": f"{action_type}Feedback",
                    f"{action}/result": f"{action_type}Result",
                }
        if self.bridge == "any" and client is not None:  # serves whatever type a subscriber asks for
            topics |= {topic: _plain(type_name) for topic, type_name in client.subscriptions.items()}
        return topics

    def _subscription_error(self, topic: str, type_name: str) -> str:
        """What rosbridge would log for this subscription ("" when it is served)."""
        if self.bridge == "any":
            return ""
        if self.bridge == "ros1" and "/msg/" in type_name:
            return f"{type_name} is not a valid type string"
        if self.bridge == "ros2" and type_name.startswith("actionlib_msgs/"):
            return f"{type_name} is not a valid type string"  # ROS 2 has no actionlib_msgs package
        known = self._listed_topics().get(topic)
        if known is not None and known != _plain(type_name):
            return f"Tried to register topic {topic} with type {type_name} but it is already established with {known}"
        return ""

    def _rosapi_topics(self, client: _Client) -> dict[str, str]:
        """Topic -> type as this bridge's rosapi lists them: ROS 1 spellings on ROS 1, ROS 2 ones (with the hidden
        action topics) on ROS 2."""
        listed = self._listed_topics(client)
        if self.bridge == "ros1":
            return listed | {"/rosout": "rosgraph_msgs/Log", "/rosout_agg": "rosgraph_msgs/Log"}
        spelled = {topic: _ros2_spelling(type_name) for topic, type_name in listed.items()}
        for action in self.topics.ros2_actions:
            action_type = self.topics.action_types.get(action, "")
            spelled[f"{action}/_action/status"] = "action_msgs/msg/GoalStatusArray"
            spelled[f"{action}/_action/feedback"] = f"{action_type}_FeedbackMessage"
        return spelled

    def _rosapi(self, client: _Client, service: str) -> tuple[bool, Any]:
        """(result, values) of a rosapi call; other services do not exist here."""
        if service == "/rosapi/topics":
            listed = self._rosapi_topics(client)
            return True, {"topics": list(listed), "types": list(listed.values())}
        if service == "/rosapi/action_servers":
            if self.bridge == "ros1":
                guessed = rosapi_ros1_action_servers(list(self._rosapi_topics(client)))
                return True, {"action_servers": guessed}
            return True, {"action_servers": list(self.topics.ros2_actions)}
        return False, f"Service {service} does not exist"

    def _send(self, client: _Client, msg: Mapping[str, Any]) -> None:
        client.queue.put_nowait((time.monotonic() + self.faults.latency_s, json.dumps(msg)))

    def _publish(self, topic: str, build: Any) -> None:
        """Send ``build(type_name)`` to every client subscribed to ``topic`` (built once per type)."""
        built: dict[str, Any] = {}
        for client in list(self._clients):
            type_name = client.subscriptions.get(topic)
            if type_name is None:
                continue
            if type_name not in built:
                built[type_name] = build(type_name)
            self._send(client, {"op": "publish", "topic": topic, "msg": built[type_name]})

    def _on_publish(self, topic: str, msg: Mapping[str, Any]) -> None:
        for action, goal_field in self.topics.ros1_actions.items():
            if topic == f"{action}/goal":
                goal_id = str(msg.get("goal_id", {}).get("id", "")) or f"goal_{self.goals_received}"
                self._start_goal(goal_id, action, False, None, msg.get("goal", {}).get(goal_field, {}))
                return
            if topic == f"{action}/cancel":
                self._cancel(str(msg.get("id", "")), action)
                return
        if topic == f"{self.topics.local_planner_action}/goal":
            self.forwarded_paths += 1

    def _on_ros2_goal(self, client: _Client, msg: Mapping[str, Any]) -> None:
        action = str(msg.get("action", ""))
        goal_field = self.topics.ros2_actions.get(action)
        action_type = str(msg.get("action_type", ""))
        served_type = self.topics.action_types.get(action)
        refusal = ""
        if goal_field is None:
            refusal = "No action server available"
        elif served_type is not None and action_type != served_type:
            refusal = f"{action_type} is not a valid type string"
        if refusal:  # rosbridge 2.x: an action_result with result false and the error as its values
            reply = {"op": "action_result", "id": msg.get("id"), "action": action, "values": refusal}
            self._send(client, {**reply, "status": m.ROS2_UNKNOWN, "result": False})
            return
        self._start_goal(str(msg.get("id")), action, True, client, msg.get("args", {}).get(goal_field, {}))

    # ----------------------------------------------------------------------------------------- goals
    def _start_goal(self, goal_id: str, action: str, ros2: bool, client: _Client | None, target: Any) -> None:
        self.goals_received += 1
        for other in self._goals.values():  # a new goal preempts the running one
            if other.action == action and other.status in (m.PENDING, m.ACTIVE):
                other.cancel.set()
        try:
            pose, _, frame = m.parse_pose(target)
        except ValueError:
            pose, frame = Pose2D(math.nan, math.nan), ""
        goal = _Goal(goal_id, action, ros2, client, m.map_to_field(pose, self.map_offset))
        self._goals[goal_id] = goal
        asyncio.get_running_loop().create_task(self._execute(goal, frame))
        if self.faults.drop_after_goals and self.goals_received == self.faults.drop_after_goals:
            self._drop(self.faults.down_s)

    def _cancel(self, goal_id: str, action: str | None = None) -> None:
        self.cancels_received += 1
        for goal in self._goals.values():
            if goal.goal_id == goal_id or (goal_id == "" and goal.action == action):
                goal.cancel.set()

    async def _execute(self, goal: _Goal, frame: str) -> None:
        goal.status = m.ACTIVE
        if frame != self.topics.map_frame or not math.isfinite(goal.target.x):
            await self._finish(goal, m.ABORTED, f"goal frame {frame!r} is not {self.topics.map_frame!r}")
            return
        move = self.robot.plan(goal.target)
        self._feedback(goal, move)
        if self.faults.abort_goals:
            cancelled = await self._wait_cancel(goal, move.planning_s / self.time_scale)
            await self._finish(goal, m.PREEMPTED if cancelled else m.ABORTED, "no valid plan (emulated fault)")
        elif self.faults.hang_goals:
            await goal.cancel.wait()
            await self._finish(goal, m.PREEMPTED, "cancelled")
        elif await self._wait_cancel(goal, move.robot_s / self.time_scale):
            await self._finish(goal, m.PREEMPTED, "cancelled")
        else:
            self.robot.finish(move)
            await self._finish(goal, m.SUCCEEDED if move.reached else m.ABORTED, move.message, move)

    async def _wait_cancel(self, goal: _Goal, seconds: float) -> bool:
        try:
            await asyncio.wait_for(goal.cancel.wait(), timeout=seconds)
            return True
        except TimeoutError:
            return False

    async def _finish(self, goal: _Goal, status: int, text: str, move: PlannedMove | None = None) -> None:
        goal.status, goal.finished_at = status, time.time()
        stamp = self.robot_clock()
        if goal.ros2:
            ros2_status = {m.SUCCEEDED: m.ROS2_SUCCEEDED, m.PREEMPTED: m.ROS2_CANCELED}.get(status, m.ROS2_ABORTED)
            reply = {"op": "action_result", "id": goal.goal_id, "action": goal.action, "values": {"result": {}}}
            if goal.client is not None and goal.client in self._clients:
                self._send(goal.client, {**reply, "status": ros2_status, "result": True})
            return
        status_msg = {"goal_id": {"stamp": m.stamp_msg(0.0), "id": goal.goal_id}, "status": status, "text": text}
        now = stamp
        self._publish(
            f"{goal.action}/result",
            lambda _t: {"header": m.header_msg(now, ""), "status": status_msg, "result": {}},
        )

    def _feedback(self, goal: _Goal, move: PlannedMove) -> None:
        here = m.field_to_map(self.robot.true_pose, self.map_offset)
        there = m.field_to_map(move.end_pose, self.map_offset)
        now, frame = self.robot_clock(), self.topics.map_frame
        if goal.ros2:
            values = {"current_pose": m.pose_stamped_msg(here, frame, now, True), "distance_remaining": 0.0}
            if goal.client is not None and goal.client in self._clients:
                feedback_msg = {"op": "action_feedback", "id": goal.goal_id, "action": goal.action, "values": values}
                self._send(goal.client, feedback_msg)
            return
        path = {"header": m.header_msg(now, frame), "poses": [m.pose_stamped_msg(p, frame, now) for p in (here, there)]}
        feedback = {
            "base_position": m.pose_stamped_msg(here, frame, now),
            "error_code": 0,
            "error_msg": "",
            "path": path,
        }
        status = {"goal_id": {"stamp": m.stamp_msg(0.0), "id": goal.goal_id}, "status": m.ACTIVE, "text": ""}
        self._publish(
            f"{goal.action}/feedback",
            lambda _t: {"header": m.header_msg(now, ""), "status": status, "feedback": feedback},
        )

    # ----------------------------------------------------------------------------------------- sensors
    async def _tick_loop(self) -> None:
        ticks = 0
        while True:
            await asyncio.sleep(self.publish_period)
            ticks += 1
            self._publish_sensors()
            if ticks % max(1, round(0.2 / self.publish_period)) == 0:
                self._publish_status()

    def _publish_sensors(self) -> None:
        faults, now = self.faults, self.robot_clock()
        if not faults.stop_scans:
            if faults.stale_scans:
                self._stale_stamp = now if self._stale_stamp is None else self._stale_stamp
            else:
                self._stale_stamp = None
            stamp = self._stale_stamp if self._stale_stamp is not None else now
            scan = self.robot.scan(stamp, faults.nan_fraction)
            frame = self.topics.laser_frame
            self._publish(self.topics.scan_topic, lambda t: m.laser_scan_msg(scan, frame, stamp, "/msg/" in t))
        if not faults.no_pose:
            pose = m.field_to_map(self.robot.estimated_pose(), self.map_offset)
            sigma = max(self.robot.params.localisation_noise, 1e-3)
            self._publish(self.topics.pose_topic, lambda t: self._pose_message(t, pose, now, sigma))

    def _pose_message(self, type_name: str, pose: Pose2D, now: float, sigma: float) -> dict[str, Any]:
        ros2, frame = "/msg/" in type_name, self.topics.map_frame
        if type_name.endswith("PoseStamped") and not type_name.endswith("CovarianceStamped"):
            return m.pose_stamped_msg(pose, frame, now, ros2)
        return m.pose_with_covariance_msg(pose, frame, now, sigma, ros2)

    def _publish_status(self) -> None:
        now = time.time()
        for goal_id in [i for i, g in self._goals.items() if g.finished_at and now - g.finished_at > 60.0]:
            del self._goals[goal_id]  # bounded memory over long rehearsals
        stamp = self.robot_clock()
        for action in self.topics.ros1_actions:
            recent = [
                {"goal_id": {"stamp": m.stamp_msg(0.0), "id": g.goal_id}, "status": g.status, "text": ""}
                for g in self._goals.values()
                if g.action == action and (g.finished_at == 0.0 or now - g.finished_at < 2.0)
            ]
            msg = {"header": m.header_msg(stamp, ""), "status_list": recent}
            self._publish(f"{action}/status", lambda _t, msg=msg: msg)


def rosapi_ros1_action_servers(topics: list[str]) -> list[str]:
    """What rosapi 0.11 (ROS 1) answers for ``/rosapi/action_servers``: a guess from topic names alone.

    Walking the topics in sorted order, a namespace whose ``cancel``, ``feedback``, ``goal``, ``result`` and
    ``status`` topics have all been seen counts as an action server, whatever their types; and it is listed once
    more after each following topic with fewer than three name parts (``/rosout``, ``/scan``), until a topic of
    another namespace comes: ``/move_base`` is typically listed three times.
    """
    wanted = ("cancel", "feedback", "goal", "result", "status")
    servers: list[str] = []
    namespace, seen = "", set[str]()
    for topic in sorted(topics):
        parts = topic.split("/")
        if len(parts) >= 3:
            here = "/".join(parts[:-1])
            if here != namespace:
                namespace, seen = here, set()
            if parts[-1] in wanted:
                seen.add(parts[-1])
        if len(seen) == len(wanted):
            servers.append(namespace)
    return servers


def _plain(type_name: str) -> str:
    """``pkg/msg/Name`` -> ``pkg/Name``; ROS 1 names unchanged."""
    parts = type_name.strip("/").split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) == 3 else type_name


def _ros2_spelling(type_name: str) -> str:
    """``pkg/Name`` -> ``pkg/msg/Name`` (as ROS 2 rosapi lists message types)."""
    parts = type_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else type_name
