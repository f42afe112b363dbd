"""Settings of the real-robot backend (``conf/backend/ros*.yaml``). Light: imports no roslibpy.

Frames: the arena (field) frame F has its origin at the inner corner of the perimeter wall; the robot's map frame
is F + ``map_offset`` (RoboRTS' ICRA 2019 map: + (0.10, 0.10) m). Every pose the backend returns is in F.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import StrEnum

from sim2real.core.checks import at_least, at_most, non_negative, one_of, positive, within
from sim2real.sensing.lidar import LidarSpec


class Navigation(StrEnum):
    """``backend.navigation``: ROS 1 move_base, ROS 1 RoboRTS global (+ local) planner actions, ROS 2 Nav2."""

    move_base = "move_base"
    roborts = "roborts"
    nav2 = "nav2"


class GoalYaw(StrEnum):
    """``backend.goal_yaw``: the goal's orientation: 0 (facing +x), the robot's current yaw, or the move's
    direction."""

    fixed = "fixed"
    keep = "keep"
    travel = "travel"


POSE_TYPES: tuple[str, ...] = ("PoseWithCovarianceStamped", "PoseStamped")
#: longest wait, sleep or budget of the backend, seconds: every wait is bounded, and one of an hour is already a hang
MAX_WAIT_S = 3600.0
#: most retries of a goal or of the drive to the start
MAX_RETRIES = 100


@dataclass
class RosParams:
    """A robot (or Gazebo) behind rosbridge_server.

    Attributes:
        kind: ``ros`` (this backend); selects the backend class.
        name: the preset's name, written to the CSV's ``backend`` column.
        host: rosbridge_server address.
        port: rosbridge_server port (9090 by default on the robot).
        navigation: ``move_base`` (ROS 1 move_base_msgs/MoveBaseAction), ``roborts`` (ROS 1
            roborts_msgs/GlobalPlannerAction, its feedback paths forwarded to the local planner) or ``nav2``
            (ROS 2 nav2_msgs/action/NavigateToPose through rosbridge 2.x action ops).
        action_name: the navigation action's name (``/move_base``, ``/global_planner_node_action``,
            ``/navigate_to_pose``).
        action_type: its type (``move_base_msgs/MoveBaseAction``, ``roborts_msgs/GlobalPlannerAction``,
            ``nav2_msgs/action/NavigateToPose``).
        goal_field: the goal message's PoseStamped field (``target_pose``, ``goal``, ``pose``).
        local_planner_action: RoboRTS only: the local planner action each non-empty global feedback path is
            forwarded to (empty: do not forward).
        local_planner_action_type: its type.
        pose_topic: localisation output (``/amcl_pose``).
        pose_type: ``geometry_msgs/PoseWithCovarianceStamped`` (stock amcl) or ``geometry_msgs/PoseStamped``
            (RoboRTS localization); ROS 2 names (``geometry_msgs/msg/...``) for nav2.
        scan_topic: the LiDAR's LaserScan topic.
        scan_type: its type (``sensor_msgs/LaserScan``; ``sensor_msgs/msg/LaserScan`` on ROS 2).
        map_frame: frame_id of the goals sent.
        map_offset: [dx, dy] metres: map frame = field frame + offset.
        goal_yaw: ``fixed`` (the yaw the env asks for), ``keep`` (the robot's current yaw) or ``travel``
            (facing the direction of the move).
        connect_timeout_s: seconds to wait for rosbridge (and the action server) when connecting.
        goal_timeout_s: seconds a move may take before it is cancelled and counted as failed.
        reset_timeout_s: seconds the drive back to the start may take.
        cancel_timeout_s: seconds to wait for the navigation stack to confirm a cancel.
        goal_retries: extra attempts after an aborted or timed-out goal before the move counts as failed.
        reset_retries: extra attempts to drive to the start before the robot counts as unavailable.
        settle_s: seconds to wait after a goal finished before a scan is accepted (robot at rest).
        scan_timeout_s: seconds to wait for a fresh, usable scan after a move.
        pose_timeout_s: seconds to wait for a pose stamped after the goal was sent.
        pose_after_finish_s: seconds to wait for a pose stamped after the goal finished; a localiser that only
            publishes while the robot moves (stock amcl) sends none, and then the newest pose stamped after the
            goal was sent is used.
        min_valid_ranges: a scan with fewer than this fraction of valid (finite, in-range) beams is rejected.
        reconnect_initial_s: first reconnection delay after the rosbridge connection dropped, seconds.
        reconnect_factor: each further delay is the previous one times this.
        reconnect_max_s: longest delay between attempts, seconds.
        reconnect_budget_s: total seconds of reconnection attempts before the robot counts as unavailable.
        max_goal_distance_m: goals farther than this from the robot's estimated position are refused.
        refuse_blocked_cells: refuse goals whose cell is blocked (obstacle or enemy), as the simulator does.
        reset_tolerance_m: a robot this close to a goal is there: reset does not drive it to the start again, and a
            failed move that still ends this close to the goal counts as reached, metres.
        lidar: the robot's LiDAR (its mounting is what detection uses).
        check_mount: before the first move, check that the first scans fit the map at the localised pose with
            ``lidar``'s mount (:mod:`sim2real.robots.ros.mount`); a mount that does not fit stops the run, naming the
            best-fitting one. ``false`` skips the check.
    """

    kind: str = "ros"
    name: str = "ros"
    host: str = "127.0.0.1"
    port: int = 9090
    navigation: Navigation = Navigation.move_base
    action_name: str = "/move_base"
    action_type: str = "move_base_msgs/MoveBaseAction"
    goal_field: str = "target_pose"
    local_planner_action: str = ""
    local_planner_action_type: str = "roborts_msgs/LocalPlannerAction"
    pose_topic: str = "/amcl_pose"
    pose_type: str = "geometry_msgs/PoseWithCovarianceStamped"
    scan_topic: str = "/scan"
    scan_type: str = "sensor_msgs/LaserScan"
    map_frame: str = "map"
    map_offset: list[float] = field(default_factory=lambda: [0.10, 0.10])
    goal_yaw: GoalYaw = GoalYaw.fixed
    connect_timeout_s: float = 10.0
    goal_timeout_s: float = 60.0
    reset_timeout_s: float = 180.0
    cancel_timeout_s: float = 5.0
    goal_retries: int = 0
    reset_retries: int = 1
    settle_s: float = 0.5
    scan_timeout_s: float = 5.0
    pose_timeout_s: float = 5.0
    pose_after_finish_s: float = 0.3
    min_valid_ranges: float = 0.1
    reconnect_initial_s: float = 0.5
    reconnect_factor: float = 2.0
    reconnect_max_s: float = 10.0
    reconnect_budget_s: float = 60.0
    max_goal_distance_m: float = 1.5
    refuse_blocked_cells: bool = True
    reset_tolerance_m: float = 0.2
    lidar: LidarSpec = field(default_factory=LidarSpec)
    check_mount: bool = True

    def __post_init__(self) -> None:
        self._check_choices()
        self._check_numbers()

    @property
    def ros2(self) -> bool:
        """True when the robot runs ROS 2 (Nav2): stamps are {sec, nanosec}, types ``pkg/msg/Type``."""
        return self.navigation == "nav2"

    def _check_choices(self) -> None:
        if self.kind != "ros":
            raise ValueError(f"backend.kind = {self.kind!r} must be 'ros' for RosParams")
        one_of("backend.navigation", self.navigation, Navigation)
        one_of("backend.goal_yaw", self.goal_yaw, GoalYaw)
        if not any(self.pose_type.endswith(f"/{name}") for name in POSE_TYPES):
            raise ValueError(
                f"backend.pose_type = {self.pose_type!r} must be a geometry_msgs PoseWithCovarianceStamped or "
                "PoseStamped"
            )
        if not self.host:
            raise ValueError("backend.host = '' must name the rosbridge server (for example 127.0.0.1)")
        for key in ("action_name", "action_type", "goal_field", "pose_topic", "scan_topic", "map_frame"):
            if not getattr(self, key):
                raise ValueError(f"backend.{key} = '' must not be empty")
        if len(self.map_offset) != 2:
            raise ValueError(f"backend.map_offset = {list(self.map_offset)} must be [dx, dy] in metres")

    def _check_numbers(self) -> None:
        within("backend.port", self.port, 1, 65535)
        positive_keys = (
            "connect_timeout_s",
            "goal_timeout_s",
            "reset_timeout_s",
            "cancel_timeout_s",
            "scan_timeout_s",
            "pose_timeout_s",
            "reconnect_initial_s",
            "reconnect_max_s",
            "max_goal_distance_m",
        )
        for key in positive_keys:
            positive(f"backend.{key}", getattr(self, key))
        for key in ("goal_retries", "reset_retries", "settle_s", "pose_after_finish_s", "reconnect_budget_s"):
            non_negative(f"backend.{key}", getattr(self, key))
        for key in [f.name for f in fields(self) if f.name.endswith("_s")]:
            at_most(f"backend.{key}", getattr(self, key), MAX_WAIT_S, why="a longer wait looks like a hang")
        for key in ("goal_retries", "reset_retries"):
            at_most(f"backend.{key}", getattr(self, key), MAX_RETRIES)
        non_negative("backend.reset_tolerance_m", self.reset_tolerance_m)
        at_least("backend.reconnect_factor", self.reconnect_factor, 1)
        within("backend.min_valid_ranges", self.min_valid_ranges, 0.0, 1.0)
