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
stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=9090)
    parser.add_argument("--measure", choices=("reconnect", "refused"), required=True)
    parser.add_argument("--moves", type=int, default=5)
    parser.add_argument("--warm-s", type=float, default=6.0, help="refused: wait this long for the caches to fill")
    args = parser.parse_args()
    world = build_world(arena="icra2019", case="1v2")
    values = {**preset("backend", "ros"), "port": args.port, "settle_s": 0.0}
    began_wall, began_cpu = time.monotonic(), resource.getrusage(resource.RUSAGE_SELF).ru_utime
    backend = RosBackend(build_params(RosParams, values, "backend"), world)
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
