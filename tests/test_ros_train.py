"""sim2real-train backend=ros end to end against the robot emulator: DQN trains through rosbridge, and a run
whose robot drops off the network stops with a clear message and continues with resume= (random agent: it
moves from the first step, so the drop comes at a known goal)."""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from sim2real.backends.sim import SimParams
from sim2real.ros.emulator import RobotEmulator
from sim2real.ros.faults import EmulatorFaults
from sim2real.runner.schema import EPISODE_COLUMNS, STEP_COLUMNS
from sim2real.world.build import make_world, world_params

pytestmark = [
    pytest.mark.timeout(240),
    pytest.mark.skipif(
        importlib.util.find_spec("sim2real.cli.train") is None,
        reason="sim2real-train (sim2real/cli/train.py) is absent",
    ),
]


@pytest.fixture
def emulator() -> Iterator[RobotEmulator]:
    world = make_world(*world_params("icra2019", "1v2"))
    emu = RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, publish_hz=50.0)
    emu.start()
    yield emu
    emu.stop()


def ros_args(emu: RobotEmulator, run_dir: Path, train_episodes: int, algo: str = "dqn") -> list[str]:
    fast_dqn = ["algo.hidden_sizes=[16,16]", "algo.buffer_size=100", "algo.batch_size=8"] if algo == "dqn" else []
    return [
        f"algo={algo}",
        "case=1v2",
        "backend=ros",
        "backend.host=127.0.0.1",
        f"backend.port={emu.port}",
        "backend.settle_s=0.0",
        "backend.reconnect_initial_s=0.1",
        "backend.reconnect_budget_s=1.0",
        "backend.scan_timeout_s=1.0",
        "backend.pose_timeout_s=1.0",
        *fast_dqn,
        f"train.episodes={train_episodes}",
        "eval.episodes=1",
        "seed=2",
        "output.progress=false",
        f"hydra.run.dir={run_dir}",
    ]


def test_dqn_trains_through_rosbridge_with_measured_exec_time(run_train, tmp_path: Path, emulator) -> None:
    run_dir = tmp_path / "run"
    done = run_train(ros_args(emulator, run_dir, train_episodes=3), timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    steps = pd.read_csv(run_dir / "steps.csv")
    assert tuple(episodes.columns) == EPISODE_COLUMNS  # the simulator backend's schema
    assert tuple(steps.columns) == STEP_COLUMNS
    assert list(episodes["phase"]) == ["train"] * 3 + ["test"]
    assert set(episodes["backend"]) == {"ros"}
    assert (episodes["exec_s"] > 0).all() and (steps["exec_s"] > 0).all()  # measured on the wall clock
    assert steps["true_x"].isna().all() and (steps["true_visible"] == -1).all()  # no ground truth on a robot
    assert len(steps) == 40 and emulator.connections >= 1


def test_robot_lost_mid_run_stops_and_resume_continues(run_train, tmp_path: Path, emulator) -> None:
    run_dir = tmp_path / "run"
    emulator.faults.drop_after_goals = 12  # after the first episode (at most 10 moves and 1 reset drive each)
    emulator.faults.down_s = float("inf")
    stopped = run_train(ros_args(emulator, run_dir, train_episodes=5, algo="random"), timeout=180)
    assert stopped.returncode == 3, stopped.stderr[-3000:]
    output = stopped.stdout + stopped.stderr
    assert "reconnect budget" in output and "resume=" in output
    kept = pd.read_csv(run_dir / "episodes.csv")
    assert 1 <= len(kept) < 5
    emulator.bring_back()
    resumed = run_train([f"resume={run_dir}"], timeout=180)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes["phase"]) == ["train"] * 5 + ["test"]
    assert list(episodes["episode"]) == [0, 1, 2, 3, 4, 0]
    assert episodes.iloc[: len(kept)].equals(kept)  # the finished episodes are kept as they were
