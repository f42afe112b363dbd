"""The sim2real-emulator console script: loopback only, serves a RosBackend, stops on Ctrl-C."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest

from sim2real.apps.emulator.cli import build_parser, emulator_from_args, main
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_world
from sim2real.robots.ros.backend import RosBackend, RosParams

pytestmark = pytest.mark.timeout(60)


def test_refuses_addresses_other_than_loopback(capsys) -> None:
    assert main(["--host", "0.0.0.0", "--port", "0"]) == 2
    assert "loopback" in capsys.readouterr().err


def test_fault_flags_reach_the_emulator() -> None:
    args = build_parser().parse_args(
        ["--port", "0", "--hang-goals", "--nan-fraction", "0.25", "--latency-s", "0.01", "--down-s", "inf"]
    )
    emulator = emulator_from_args(args)
    faults = emulator.faults
    assert faults.hang_goals and not faults.abort_goals
    assert (faults.nan_fraction, faults.latency_s, faults.down_s) == (0.25, 0.01, float("inf"))


def test_console_script_serves_a_backend_and_stops_on_ctrl_c() -> None:
    command = [sys.executable, "-c", "from sim2real.apps.emulator.cli import main; raise SystemExit(main())"]
    process = subprocess.Popen(
        [*command, "--host", "127.0.0.1", "--port", "0", "--time-scale", "1000", "--robot", "sim"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        banner = process.stdout.readline()
        port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", banner).group(1))
        world = build_world(arena="icra2019", case="1v2")
        values = {**preset("backend", "ros"), "port": port, "settle_s": 0.0, "connect_timeout_s": 5.0}
        backend = RosBackend(build_params(RosParams, values, "backend"), world)
        try:
            start = backend.reset(world.case.start_pose)
            assert abs(start.estimated_pose.x - 0.5) < 0.2
            assert backend.move_to(type(start.estimated_pose)(1.5, 0.5, 0.0)).reached
        finally:
            backend.close()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=10) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=5)
