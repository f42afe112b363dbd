"""``sim2real-emulator``: a rosbridge-protocol robot emulator on loopback, backed by the simulator.

Rehearse a real-robot run without a robot::

    sim2real-emulator --host 127.0.0.1 --port 9090 --time-scale 20 &
    sim2real-train backend=ros backend.host=127.0.0.1 backend.port=9090 ...

Fault flags (``--hang-goals``, ``--abort-goals``, ``--drop-after-goals N``, ``--down-s S``, ``--stop-scans``,
``--stale-scans``, ``--nan-fraction F``, ``--no-pose``, ``--latency-s S``, ``--report-errors``) make it misbehave
as real robots do, ``--lidar-mount-yaw`` mounts its LiDAR otherwise than the client is told; ``--bridge ros1|ros2``
makes it a particular rosbridge, ``--clock-rate R`` a slow or fast simulation clock.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys
from collections.abc import Sequence

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import BRIDGES, LOOPBACK, RobotEmulator
from sim2real.core.errors import ConfigError
from sim2real.experiment.factory import build_backend_params, build_world
from sim2real.robots.sim import SimParams


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sim2real-emulator",
        description="A rosbridge v2 server on loopback that emulates the robot with sim2real's simulator.",
    )
    parser.add_argument("--host", default="127.0.0.1", help=f"loopback address to bind, one of {LOOPBACK}")
    parser.add_argument("--port", type=int, default=9090, help="port (0 picks a free one; default 9090)")
    parser.add_argument("--arena", default="icra2019", help="arena preset (conf/arena)")
    parser.add_argument("--case", default="1v2", help="case preset (conf/case): where the enemies stand")
    parser.add_argument("--robot", default="twin", help="simulator preset (conf/backend: sim or twin) for noise")
    parser.add_argument("--time-scale", type=float, default=1.0, help="robot-clock seconds per wall second")
    offset_help = "map frame = field frame + offset, metres (default 0.10 0.10, the RoboRTS map)"
    parser.add_argument(
        "--map-offset", type=float, nargs=2, default=(0.10, 0.10), metavar=("DX", "DY"), help=offset_help
    )
    parser.add_argument("--publish-hz", type=float, default=20.0, help="scan and pose rate, Hz")
    parser.add_argument("--seed", type=int, default=0)
    mount_help = "the emulated robot's LiDAR mount yaw, radians (default: the --robot preset's, RoboRTS's 1.57)"
    parser.add_argument("--lidar-mount-yaw", type=float, default=None, help=mount_help)
    bridge_help = "which rosbridge to be: any (serves every interface), ros1 (0.11, no ROS 2 actions), ros2 (>= 2.0)"
    parser.add_argument("--bridge", choices=BRIDGES, default="any", help=bridge_help)
    rate_help = "robot-clock (stamp) seconds per wall second, e.g. 0.5 for a Gazebo /clock at half real time"
    parser.add_argument("--clock-rate", type=float, default=1.0, help=rate_help)
    parser.add_argument("--clock-offset-s", type=float, default=0.0, help="robot clock minus wall clock at start, s")
    faults = parser.add_argument_group("faults")
    faults.add_argument("--drop-after-goals", type=int, default=0, help="cut every connection at the N-th goal")
    down_help = "refuse connections this long after a drop (inf: never come back)"
    faults.add_argument("--down-s", type=float, default=0.0, help=down_help)
    faults.add_argument("--hang-goals", action="store_true", help="goals never finish until cancelled")
    faults.add_argument("--abort-goals", action="store_true", help="every goal is aborted")
    faults.add_argument("--stop-scans", action="store_true", help="publish no LaserScan")
    faults.add_argument("--stale-scans", action="store_true", help="scans keep an old stamp")
    faults.add_argument("--nan-fraction", type=float, default=0.0, help="fraction of ranges sent as null")
    faults.add_argument("--no-pose", action="store_true", help="publish no pose")
    faults.add_argument("--latency-s", type=float, default=0.0, help="delay of every message sent, seconds")
    errors_help = "answer protocol errors with status messages (rosbridge_suite only logs them)"
    faults.add_argument("--report-errors", action="store_true", help=errors_help)
    parser.add_argument("-v", "--verbose", action="store_true")
    return parser


def faults_from_args(args: argparse.Namespace) -> EmulatorFaults:
    return EmulatorFaults(
        drop_after_goals=args.drop_after_goals,
        down_s=args.down_s,
        hang_goals=args.hang_goals,
        abort_goals=args.abort_goals,
        stop_scans=args.stop_scans,
        stale_scans=args.stale_scans,
        nan_fraction=args.nan_fraction,
        no_pose=args.no_pose,
        latency_s=args.latency_s,
        report_errors=args.report_errors,
    )


def emulator_from_args(args: argparse.Namespace) -> RobotEmulator:
    """Build (not start) the emulator an argument list describes. Raises ValueError/ConfigError on bad values."""
    world = build_world(arena=args.arena, case=args.case)
    sim_params = build_backend_params(args.robot)
    if not isinstance(sim_params, SimParams):
        raise ConfigError(
            f"--robot {args.robot}: the emulator plays a simulated robot, not a {sim_params.kind} backend"
        )
    if args.lidar_mount_yaw is not None:  # a robot whose LiDAR is mounted otherwise than the client is told
        if not math.isfinite(args.lidar_mount_yaw):
            raise ConfigError(f"--lidar-mount-yaw {args.lidar_mount_yaw} must be a finite number of radians")
        lidar = dataclasses.replace(sim_params.lidar, mount_yaw=args.lidar_mount_yaw)
        sim_params = dataclasses.replace(sim_params, lidar=lidar)
    return RobotEmulator(
        world,
        sim_params,
        faults_from_args(args),
        host=args.host,
        port=args.port,
        time_scale=args.time_scale,
        map_offset=tuple(args.map_offset),
        publish_hz=args.publish_hz,
        seed=args.seed,
        bridge=args.bridge,
        clock_rate=args.clock_rate,
        clock_offset_s=args.clock_offset_s,
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(asctime)s %(message)s")
    try:
        emulator = emulator_from_args(args)
        emulator.start()
    except (ValueError, ConfigError, RuntimeError, TimeoutError) as err:
        print(f"sim2real-emulator: {err}", file=sys.stderr)
        return 2
    where = f"{emulator.url} (case {args.case}, time scale {args.time_scale})"
    print(f"sim2real-emulator: serving rosbridge on {where}; Ctrl-C stops it", flush=True)
    try:
        emulator.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
