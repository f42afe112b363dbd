"""Measure how the real-robot backend copes with a rosbridge outage and a slow robot clock, against a bridge on
loopback (``sim2real-emulator`` in another process, or a real rosbridge_server).

    sim2real-emulator --port 9090 --time-scale 1000 --robot sim --drop-after-goals 2 --down-s 4.5 &
    .venv/bin/python scripts/bench_ros_faults.py --port 9090 --measure reconnect

    sim2real-emulator --port 9090 --time-scale 1000 --robot sim --publish-hz 10 --clock-rate 0.8 &
    .venv/bin/python scripts/bench_ros_faults.py --port 9090 --measure refused

``reconnect``: the second goal makes the emulator drop every connection for ``--down-s``; prints how long the
backend took to reconnect (from its own message) and the move's robot_s. ``refused``: after the sensor caches have
filled, ``--moves`` moves off the field (refused before sending); prints their robot_s (the cost of a refused move).
The backend's defaults are used (connect_timeout_s 10, back-off 0.5 s x 2 up to 10 s), except settle_s. The last
stdout line is one JSON object. ``--dry-run`` checks the arguments and prints the plan. Exit status: 0 measured,
2 bad arguments, 3 no bridge at ``--port`` (start the emulator first).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import resource
import statistics
import sys
import time

from sim2real.core.types import Pose2D
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_world
from sim2real.robots.base import RobotUnavailable
from sim2real.robots.ros.backend import RosBackend, RosParams

PROG = "bench_ros_faults.py"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=9090)
    parser.add_argument("--measure", choices=("reconnect", "refused"), required=True)
    parser.add_argument("--moves", type=int, default=5)
    parser.add_argument("--warm-s", type=float, default=6.0, help="refused: wait this long for the caches to fill")
    parser.add_argument("--dry-run", action="store_true", help="check the arguments, print the plan, stop")
    args = parser.parse_args(argv)
    if not 1 <= args.port <= 65535:
        parser.error(f"--port {args.port}: a TCP port is 1..65535")
    if args.moves < 1:
        parser.error(f"--moves {args.moves}: at least 1 move")
    if not (math.isfinite(args.warm_s) and 0 <= args.warm_s <= 600):
        parser.error(f"--warm-s {args.warm_s}: seconds in 0..600")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    world = build_world(arena="icra2019", case="1v2")
    values = {**preset("backend", "ros"), "port": args.port, "settle_s": 0.0}
    params = build_params(RosParams, values, "backend")
    if args.dry_run:
        print(json.dumps({"measure": args.measure, "port": args.port, "moves": args.moves, "warm_s": args.warm_s}))
        return 0
    began_wall, began_cpu = time.monotonic(), resource.getrusage(resource.RUSAGE_SELF).ru_utime
    try:
        backend = RosBackend(params, world)
    except RobotUnavailable as err:
        print(f"{PROG}: {err} (start the emulator first: see --help)", file=sys.stderr)
        return 3
    row, col = world.grid.cell_of(*world.case.start)
    east = Pose2D(*world.grid.centre((row, col + 1)), 0.0)
    west = Pose2D(*world.grid.centre((row, col - 1)), 0.0)  # off the field: refused, never sent
    result: dict[str, object] = {"measure": args.measure}
    try:
        backend.reset(world.case.start_pose)  # goal 1 when the robot is not at the start, else none
        if args.measure == "reconnect":
            outcome = backend.move_to(east)
            if "dropped" not in outcome.message:  # the reset sent no goal: this was goal 1, the drop is goal 2
                backend.move_to(world.case.start_pose)
                outcome = backend.move_to(east)
            took = re.search(r"reconnected after ([0-9.]+) s", outcome.message)
            result |= {"reconnect_s": float(took.group(1)) if took else None, "move_robot_s": outcome.robot_s}
            result["message"] = outcome.message
        else:
            time.sleep(args.warm_s)
            costs = [backend.move_to(west).robot_s for _ in range(args.moves)]
            result |= {"refused_robot_s_median": statistics.median(costs), "refused_robot_s": costs}
            moved = backend.move_to(east)
            result |= {"move_reached": moved.reached, "move_robot_s": moved.robot_s}
    except RobotUnavailable as err:
        result["robot_unavailable"] = str(err)
    finally:
        backend.close()
    result["wall_s"] = time.monotonic() - began_wall
    result["cpu_s"] = resource.getrusage(resource.RUSAGE_SELF).ru_utime - began_cpu
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
