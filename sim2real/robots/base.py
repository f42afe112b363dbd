"""What every robot backend (simulator, digital twin, real robot through rosbridge) provides."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol, get_args, runtime_checkable

from sim2real.core.types import Pose2D, Scan

if TYPE_CHECKING:
    from sim2real.robots.gap import Field

#: Why an iteration ended as it did (steps.csv ``outcome``):
#: ``reached`` the goal cell; the robot stayed because the goal was ``blocked`` (obstacle or enemy cell),
#: ``off_field`` (outside the field or grid) or ``refused`` (real robot: farther than
#: ``backend.max_goal_distance_m`` from its estimate); ``nav_failed``: the simulators' modelled navigation
#: failure; real robot: the navigation stack ``aborted`` the goal (aborted, rejected, preempted, lost, or the bridge
#: refused it), it did not finish within ``backend.goal_timeout_s`` (``timeout``, cancelled), or the rosbridge
#: connection dropped during the move (``disconnected``; reconnected, goal cancelled).
Outcome = Literal["reached", "blocked", "off_field", "refused", "nav_failed", "aborted", "timeout", "disconnected"]
OUTCOMES: tuple[str, ...] = get_args(Outcome)


@dataclass(frozen=True)
class MoveOutcome:
    """The result of one iteration (or of a reset) as the robot reports it.

    Attributes:
        scan: the first scan taken after the move finished (laser frame).
        estimated_pose: the robot's own localisation estimate, map frame.
        robot_s: robot-clock seconds the iteration took (planning + travel + settling + sensing).
        reached: whether the robot reached the goal.
        message: why not, when it did not (empty otherwise).
        true_pose: ground-truth pose, map frame (simulators only; None on a real robot).
        true_visible: ground-truth number of enemies the LiDAR sees (simulators only; None on a real robot).
        outcome: why the iteration ended so (:data:`Outcome`); ``reached`` exactly when ``reached`` is True.
    """

    scan: Scan
    estimated_pose: Pose2D
    robot_s: float
    reached: bool = True
    message: str = ""
    true_pose: Pose2D | None = None
    true_visible: int | None = None
    outcome: Outcome = "reached"

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"MoveOutcome.outcome = {self.outcome!r} must be one of {list(OUTCOMES)}")
        if self.reached != (self.outcome == "reached"):
            raise ValueError(
                f"MoveOutcome(reached={self.reached}, outcome={self.outcome!r}): outcome is 'reached' exactly when "
                "the robot reached the goal; a failed move names why"
            )


class Backend(Protocol):
    """A robot that can be sent to a goal pose and reports a scan and its pose afterwards."""

    #: robot-clock seconds per wall second (a simulator faster than real time has > 1; a real robot 1).
    real_time_factor: float
    #: True when ``robot_s`` is measured on a wall clock (a real robot) rather than modelled.
    measures_time: bool

    def reset(self, start: Pose2D, seed: int | None = None) -> MoveOutcome:
        """Put the robot at ``start`` (a real robot drives there) and report the first scan and pose."""
        ...

    def move_to(self, goal: Pose2D) -> MoveOutcome:
        """Send the robot to ``goal`` (map frame), wait until it is there or has given up, then sense."""
        ...

    def close(self) -> None:
        """Release connections; cancel anything still running."""
        ...


@runtime_checkable
class SimulatedField(Protocol):
    """A backend that simulates the field it drives on (the simulator and its twin): the field drawn from its
    reality gap, and a scan from any cell of it (what the expected optimum probes)."""

    field: Field

    def sense_in(self, cell: tuple[int, int]) -> MoveOutcome:
        """Scan and pose of the robot stopped in ``cell`` (row, col), without moving it there."""
        ...


class RobotUnavailable(RuntimeError):
    """The robot cannot be reached (connection lost past its reconnect budget, no sensor data in time).

    The runner reacts by keeping every finished episode (they are checkpointed), discarding the episode in
    progress, and exiting non-zero with this message; ``resume=<run dir>`` continues later.
    """
