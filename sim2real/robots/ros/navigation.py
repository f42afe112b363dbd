"""Navigation goals through rosbridge: ROS 1 actionlib (move_base, RoboRTS) and ROS 2 actions (Nav2).

ROS 1 actions are spoken on their topics directly (``<action>/goal``, ``/cancel``, ``/status``, ``/result``,
``/feedback``) rather than through ``roslibpy.ros1.actionlib.ActionClient``: that client blocks 3 s for a status
message on creation, and after a cancel it can report PREEMPTING while the terminal status sits in the result
message, which it drops. Subscribing to ``<action>/result`` gives the true final status. ROS 2 goals go through
``roslibpy.ActionClient`` (rosbridge 2.x ``send_action_goal`` / ``cancel_action_goal``); whether the bridge serves
the action at all, with the configured type, is read from rosapi's topic types before the first goal
(:func:`~sim2real.robots.ros.rosapi.ros2_action_problem`), because a bridge without ROS 2 action support ignores the
goal (it logs "Unknown operation: send_action_goal") and a goal would just time out. What rosbridge answers instead
of a result ("No action server available", "... is not a valid type string") is kept as the result's text.
None of the navigation stacks times out on its own: every wait here is bounded by the caller's timeout. Goal ids
are random (uuid4): unique across runs and processes, and no draw from the seeded generators.
"""

from __future__ import annotations

import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Protocol

import roslibpy

from sim2real.robots.ros import messages as m
from sim2real.robots.ros import rosapi
from sim2real.robots.ros.link import Received, RosbridgeLink, TopicCache
from sim2real.robots.ros.params import RosParams


class LinkLost(ConnectionError):
    """The rosbridge connection dropped while a goal was running."""


@dataclass(frozen=True)
class GoalResult:
    """How a goal ended.

    Attributes:
        succeeded: the stack reports the goal reached.
        status: the stack's status name (SUCCEEDED, ABORTED, PREEMPTED, CANCELED, ...).
        text: the stack's explanation, if any (or the bridge's, when it could not send the goal).
        stamp: robot-clock seconds when the result was stamped (None when the message carries no stamp).
        bridge_refused: rosbridge could not deliver the goal (no action server, unknown type): the navigation
            stack never saw it.
    """

    succeeded: bool
    status: str
    text: str = ""
    stamp: float | None = None
    bridge_refused: bool = False


@dataclass
class GoalHandle:
    """One goal sent."""

    goal_id: str
    done: threading.Event = field(default_factory=threading.Event)
    result: GoalResult | None = None


class Navigator(Protocol):
    def wait_for_server(self, timeout_s: float) -> str:
        """ "" once the action server is there, else why not (after at most ``timeout_s`` seconds)."""
        ...

    def send(self, target: dict[str, Any]) -> GoalHandle: ...
    def wait(self, handle: GoalHandle, timeout_s: float) -> GoalResult | None: ...
    def cancel(self, handle: GoalHandle) -> None: ...


def _new_goal_id(prefix: str) -> str:
    return f"sim2real_{prefix}_{uuid.uuid4().hex}"


def _wait_handle(link: RosbridgeLink, handle: GoalHandle, timeout_s: float) -> GoalResult | None:
    """Wait for ``handle``'s result at most ``timeout_s`` seconds; raise LinkLost when the connection drops."""
    deadline = time.monotonic() + timeout_s
    while not handle.done.wait(min(0.02, max(0.0, deadline - time.monotonic()))):
        if link.lost.is_set() or not link.connected:
            raise LinkLost(f"{link.where}: connection lost while goal {handle.goal_id} was running")
        if time.monotonic() >= deadline:
            return None
    return handle.result


class Ros1ActionNavigator:
    """A ROS 1 actionlib client on the action's topics (move_base, RoboRTS global planner)."""

    def __init__(self, link: RosbridgeLink, params: RosParams) -> None:
        self.link, self.params = link, params
        self.status = TopicCache(keep=5)
        self.active: GoalHandle | None = None
        self._handles: dict[str, GoalHandle] = {}
        self._forwarded = 0
        name, action_type = params.action_name, params.action_type
        link.subscribe(f"{name}/result", m.action_message_type(action_type, "Result"), self._on_result)
        link.subscribe(f"{name}/status", "actionlib_msgs/GoalStatusArray", self.status.add)
        if params.local_planner_action:
            link.subscribe(f"{name}/feedback", m.action_message_type(action_type, "Feedback"), self._on_feedback)

    def wait_for_server(self, timeout_s: float) -> str:
        """ "" once the action server has published a status (actionlib servers do so at 5 Hz or more)."""
        since = time.monotonic()
        if self.status.wait_for(lambda item: item.arrived >= since - 1.0, timeout_s) is not None:
            return ""
        where = f"{self.params.action_name}/status"
        return f"no status message on {where} within {timeout_s} s: is the navigation stack running?"

    def send(self, target: dict[str, Any]) -> GoalHandle:
        handle = GoalHandle(_new_goal_id("goal"))
        self._handles[handle.goal_id] = handle
        self.active = handle
        goal_msg = {
            "header": m.header_msg(0.0, ""),
            "goal_id": {"stamp": m.stamp_msg(0.0), "id": handle.goal_id},
            "goal": {self.params.goal_field: target},
        }
        goal_type = m.action_message_type(self.params.action_type, "Goal")
        self.link.publish(f"{self.params.action_name}/goal", goal_type, goal_msg)
        return handle

    def wait(self, handle: GoalHandle, timeout_s: float) -> GoalResult | None:
        return _wait_handle(self.link, handle, timeout_s)

    def cancel(self, handle: GoalHandle) -> None:
        cancel = {"stamp": m.stamp_msg(0.0), "id": handle.goal_id}
        self.link.publish(f"{self.params.action_name}/cancel", "actionlib_msgs/GoalID", cancel)
        if self.params.local_planner_action:
            every = {"stamp": m.stamp_msg(0.0), "id": ""}
            self.link.publish(f"{self.params.local_planner_action}/cancel", "actionlib_msgs/GoalID", every)

    def _on_result(self, msg: dict[str, Any]) -> None:
        status = msg.get("status", {})
        handle = self._handles.get(str(status.get("goal_id", {}).get("id", "")))
        if handle is None or handle.done.is_set():
            return
        code = int(status.get("status", m.LOST))
        name = m.ROS1_STATUS_NAMES[code] if 0 <= code < len(m.ROS1_STATUS_NAMES) else str(code)
        stamp = m.stamp_seconds(msg.get("header", {}).get("stamp")) or None
        handle.result = GoalResult(code == m.SUCCEEDED, name, str(status.get("text", "")), stamp)
        handle.done.set()

    def _on_feedback(self, msg: dict[str, Any]) -> None:
        """RoboRTS: forward each non-empty global path of the active goal to the local planner."""
        active = self.active
        goal_id = str(msg.get("status", {}).get("goal_id", {}).get("id", ""))
        path = msg.get("feedback", {}).get("path", {})
        if active is None or goal_id != active.goal_id or active.done.is_set() or not path.get("poses"):
            return
        self._forwarded += 1
        local = {
            "header": m.header_msg(0.0, ""),
            "goal_id": {"stamp": m.stamp_msg(0.0), "id": f"{goal_id}_local_{self._forwarded}"},
            "goal": {"route": path},
        }
        type_name = m.action_message_type(self.params.local_planner_action_type, "Goal")
        self.link.publish(f"{self.params.local_planner_action}/goal", type_name, local)


class Nav2Navigator:
    """A ROS 2 action client (Nav2 NavigateToPose) through rosbridge 2.x action ops."""

    def __init__(self, link: RosbridgeLink, params: RosParams) -> None:
        self.link, self.params = link, params
        self.active: GoalHandle | None = None
        self.client: roslibpy.ActionClient | None = None
        self._ids: dict[str, str] = {}  # our goal id -> roslibpy's request id
        link.on_connect(self._make_client)
        if link.ros is not None:
            self._make_client(link.ros)

    def _make_client(self, ros: roslibpy.Ros) -> None:
        self.client = roslibpy.ActionClient(ros, self.params.action_name, self.params.action_type)

    def wait_for_server(self, timeout_s: float) -> str:
        """ "" once rosapi's topic types show the action served with the configured type; else why not (at once for
        a ROS 1 bridge or a wrong type, after ``timeout_s`` seconds for a server that is not there)."""
        deadline = time.monotonic() + timeout_s
        name, action_type = self.params.action_name, self.params.action_type
        while True:
            remaining = max(deadline - time.monotonic(), 0.05)
            listed = rosapi.topic_types(self.link, min(remaining, 3.0))
            why, may_come = ("", True) if listed is None else rosapi.ros2_action_problem(name, action_type, listed)
            if listed is not None and (not why or not may_come):
                return why
            if time.monotonic() >= deadline:
                if listed is None:
                    return (
                        f"rosapi did not answer {rosapi.TOPICS_SERVICE} within {timeout_s} s: backend.navigation = "
                        "nav2 checks the action server through rosapi (started with rosbridge_server)"
                    )
                return why
            time.sleep(0.2)

    def send(self, target: dict[str, Any]) -> GoalHandle:
        if self.client is None:
            raise LinkLost(f"{self.link.where}: no action client (not connected)")
        handle = GoalHandle(_new_goal_id("nav2"))
        self.active = handle

        def finished(result: Any) -> None:
            self._store(handle, result)

        def refused(result: Any) -> None:
            self._store(handle, result, refused=True)

        request_id = self.client.send_goal(
            {self.params.goal_field: target, "behavior_tree": ""}, finished, lambda _feedback: None, refused
        )
        self._ids[handle.goal_id] = str(request_id)
        return handle

    def wait(self, handle: GoalHandle, timeout_s: float) -> GoalResult | None:
        return _wait_handle(self.link, handle, timeout_s)

    def cancel(self, handle: GoalHandle) -> None:
        request_id = self._ids.get(handle.goal_id)
        if self.client is not None and request_id is not None:
            self.client.cancel_goal(request_id)

    @staticmethod
    def _store(handle: GoalHandle, result: Any, refused: bool = False) -> None:
        """A result (``refused``: roslibpy's errback, i.e. rosbridge's ``result: false`` with its error text)."""
        status = result.get("status") if hasattr(result, "get") else None
        code = int(getattr(status, "value", status if status is not None else m.ROS2_UNKNOWN))
        name = m.ROS2_STATUS_NAMES[code] if 0 <= code < len(m.ROS2_STATUS_NAMES) else str(code)
        values = result.get("values") if hasattr(result, "get") else None
        text = values if isinstance(values, str) else ""
        handle.result = GoalResult(code == m.ROS2_SUCCEEDED and not refused, name, text, bridge_refused=refused)
        handle.done.set()


def make_navigator(link: RosbridgeLink, params: RosParams) -> Navigator:
    """The navigator for ``params.navigation``."""
    return Nav2Navigator(link, params) if params.ros2 else Ros1ActionNavigator(link, params)


__all__ = ["GoalHandle", "GoalResult", "LinkLost", "Navigator", "Received", "make_navigator"]
