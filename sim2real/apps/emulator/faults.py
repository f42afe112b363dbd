"""Fault switches of the robot emulator: the failures a real robot behind rosbridge shows.

Every switch can be set on the ``sim2real-emulator`` command line or flipped at run time from a test (plain
attribute writes; the emulator reads them on every message).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim2real.core.checks import non_negative, within


@dataclass
class EmulatorFaults:
    """What goes wrong on the emulated robot.

    Attributes:
        drop_after_goals: close every client connection when this many goals have been received (0: never).
        down_s: after a drop, refuse new connections for this many seconds (inf: rosbridge never comes back).
        hang_goals: goals never finish on their own (the navigation stack keeps replanning); a cancel ends them.
        abort_goals: every goal is aborted after its planning time ("valid plan could not be found").
        stop_scans: no LaserScan messages are published.
        stale_scans: scans keep arriving but carry the stamp of the moment this switch was set.
        nan_fraction: fraction of beams whose range is NaN (sent as JSON null); 1 = a blind LiDAR.
        no_pose: no localisation (pose) messages are published.
        latency_s: extra delay of every message the emulator sends, seconds.
        report_errors: answer a protocol error (unknown op, bad type) with a rosbridge v2 ``status`` message, as
            some bridges do; off, the error is only logged, as rosbridge_suite does.
    """

    drop_after_goals: int = 0
    down_s: float = 0.0
    hang_goals: bool = False
    abort_goals: bool = False
    stop_scans: bool = False
    stale_scans: bool = False
    nan_fraction: float = 0.0
    no_pose: bool = False
    latency_s: float = 0.0
    report_errors: bool = False

    def __post_init__(self) -> None:
        non_negative("faults.drop_after_goals", self.drop_after_goals)
        non_negative("faults.down_s", self.down_s)  # inf is allowed: the bridge never comes back
        within("faults.nan_fraction", self.nan_fraction, 0.0, 1.0)
        within("faults.latency_s", self.latency_s, 0.0, float("inf"), open_high=True)
