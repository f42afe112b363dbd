"""Asking the bridge what the robot serves, through rosapi (started with rosbridge_server by its launch files).

rosbridge_suite answers a bad request only in its own log ("Unknown operation: send_action_goal",
"sensor_msgs/msg/LaserScan is not a valid type string"): a subscription with a wrong type simply stays silent. So
the backend asks rosapi which topics exist and compares their types with its own configuration before the first
move, turning a silent mismatch into an error that names the key. A bridge without rosapi is not checked (the
backend's own bounded waits still catch what is missing).

Actions are checked through their topics' types too: a ROS 1 action server publishes ``<action>/status``
(``actionlib_msgs/GoalStatusArray``), a ROS 2 one the hidden ``<action>/_action/status``
(``action_msgs/msg/GoalStatusArray``) and ``<action>/_action/feedback`` (``<pkg>/action/<Name>_FeedbackMessage``).
rosapi's ``/rosapi/action_servers`` is not used: on ROS 1 (rosapi 0.11) it guesses servers from topic names alone,
whatever their types, and lists some several times.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import roslibpy

from sim2real.robots.ros.link import RosbridgeLink

TOPICS_SERVICE = "/rosapi/topics"  # ROS 1 and ROS 2 rosapi: {topics: [...], types: [...]}


@dataclass(frozen=True)
class ServiceReply:
    """What a service call came back with.

    Attributes:
        ok: the bridge called the service (``result`` true).
        values: the response (ok) or the bridge's error text (not ok).
    """

    ok: bool
    values: Any


def call(link: RosbridgeLink, service: str, timeout_s: float) -> ServiceReply | None:
    """Call ``service`` with no arguments; None when no reply came within ``timeout_s`` (or no connection)."""
    if link.ros is None:
        return None
    done = threading.Event()
    replies: list[ServiceReply] = []

    def answer(ok: bool, values: Any) -> None:
        replies.append(ServiceReply(ok, values))
        done.set()

    roslibpy.Service(link.ros, service, "", reconnect_on_close=False).call(
        roslibpy.ServiceRequest({}), lambda values: answer(True, values), lambda values: answer(False, values)
    )
    return replies[0] if done.wait(timeout_s) else None


def topic_types(link: RosbridgeLink, timeout_s: float) -> dict[str, str] | None:
    """Topic name -> type as rosapi lists them; None when rosapi does not answer or answers with an error."""
    reply = call(link, TOPICS_SERVICE, timeout_s)
    if reply is None or not reply.ok or not hasattr(reply.values, "get"):
        return None
    return dict(zip(reply.values.get("topics", []), reply.values.get("types", []), strict=False))


def plain_type(type_name: str) -> str:
    """``pkg/msg/Name`` or ``pkg/action/Name`` -> ``pkg/Name`` (ROS 2 names with the ROS 1 spelling)."""
    parts = type_name.strip("/").split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) == 3 else type_name.strip("/")


def type_mismatch(key: str, wanted: str, topic: str, listed: dict[str, str]) -> str:
    """Why subscribing to ``topic`` as ``wanted`` would stay silent on this bridge ("" when it would work).

    ``listed`` is :func:`topic_types`. A ROS 1 bridge (types listed as ``pkg/Name``) rejects the ROS 2 spelling
    ``pkg/msg/Name``; a ROS 2 bridge takes both; any bridge rejects another message type.
    """
    if topic not in listed:
        shown = ", ".join(sorted(listed)[:12]) + (", ..." if len(listed) > 12 else "")
        return f"the robot publishes no {topic} (the bridge lists {len(listed)} topics: {shown}); set {key}"
    have = listed[topic]
    if plain_type(have) != plain_type(wanted):
        return f"{key} = {wanted}, but the robot publishes {topic} as {have}"
    if "/msg/" in wanted and "/msg/" not in have:
        return (
            f"{key} = {wanted} is a ROS 2 type name, and this ROS 1 bridge lists {topic} as {have} (rosbridge would "
            f"answer '{wanted} is not a valid type string' in its log): use a ROS 1 preset (backend=ros or "
            "ros_roborts)"
        )
    return ""


def is_ros1_listing(listed: dict[str, str]) -> bool:
    """Whether ``listed`` (:func:`topic_types`) comes from a ROS 1 bridge: every type in the ROS 1 spelling
    ``pkg/Name`` (ROS 2 rosapi lists ``pkg/msg/Name``)."""
    return bool(listed) and all(len(t.strip("/").split("/")) == 2 for t in listed.values())


def ros2_action_problem(action_name: str, action_type: str, listed: dict[str, str]) -> tuple[str, bool]:
    """Why the bridge serves no ROS 2 action ``action_name`` of ``action_type`` ("" when it does), and whether
    waiting could help (False: the bridge is of the wrong kind or the type is wrong; True: not there yet).

    ``listed`` is :func:`topic_types`.
    """
    status, feedback = f"{action_name}/_action/status", f"{action_name}/_action/feedback"
    wanted_feedback = f"{action_type}_FeedbackMessage"
    if is_ros1_listing(listed):
        ros1 = listed.get(f"{action_name}/status", "")
        what = f"; {action_name} there is a ROS 1 actionlib server ({action_name}/status is {ros1})" if ros1 else ""
        example = next(iter(listed.values()))
        return (
            f"this is a ROS 1 bridge (rosapi lists ROS 1 types such as {example}){what}: backend.navigation = nav2 "
            "needs a ROS 2 rosbridge_server >= 2.0 (action support) with Nav2; a ROS 1 robot runs move_base or "
            "RoboRTS: use backend=ros or backend=ros_roborts",
            False,
        )
    if listed.get(status) == "action_msgs/msg/GoalStatusArray":
        have = listed.get(feedback)
        if have is not None and have != wanted_feedback:
            served = have.removesuffix("_FeedbackMessage")
            return f"backend.action_type = {action_type}, but the robot serves {action_name} as {served}", False
        return "", False
    if action_name + "/status" in listed:
        return (
            f"{action_name} is a ROS 1 actionlib server ({action_name}/status is {listed[action_name + '/status']}), "
            "not a ROS 2 action: backend.navigation = nav2 cannot send it goals",
            False,
        )
    servers = sorted(t.removesuffix("/_action/status") for t in listed if t.endswith("/_action/status"))
    return f"no action server {action_name} (the bridge lists ROS 2 actions {servers}): is Nav2 running?", True
