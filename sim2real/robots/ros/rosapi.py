"""Asking the bridge what the robot serves, through rosapi (started with rosbridge_server by its launch files).

rosbridge_suite answers a bad request only in its own log ("Unknown operation: send_action_goal",
"sensor_msgs/msg/LaserScan is not a valid type string"): a subscription with a wrong type simply stays silent. So
the backend asks rosapi which topics (and ROS 2 action servers) exist and compares their types with its own
configuration before the first move, turning a silent mismatch into an error that names the key. A bridge without
rosapi is not checked (the backend's own bounded waits still catch what is missing).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import roslibpy

from sim2real.robots.ros.link import RosbridgeLink

TOPICS_SERVICE = "/rosapi/topics"  # ROS 1 and ROS 2 rosapi: {topics: [...], types: [...]}
ACTION_SERVERS_SERVICE = "/rosapi/action_servers"  # ROS 2 rosapi of rosbridge >= 2.0: {action_servers: [...]}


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


def action_servers(link: RosbridgeLink, timeout_s: float) -> ServiceReply | None:
    """rosapi's ROS 2 action servers (``values``: list of names when ok, the bridge's error text when not)."""
    reply = call(link, ACTION_SERVERS_SERVICE, timeout_s)
    if reply is None or not reply.ok:
        return reply
    values = reply.values.get("action_servers", []) if hasattr(reply.values, "get") else []
    return ServiceReply(True, [str(v) for v in values])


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
