"""sim2real-train backend=ros end to end against the robot emulator: DQN trains through rosbridge, and a run
whose robot drops off the network stops with a clear message and continues with resume= (random agent: it
moves from the first step, so the drop comes at a known goal)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import RobotEmulator
from sim2real.experiment.factory import build_world
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, STEP_COLUMNS
from sim2real.robots.sim import SimParams

pytestmark = pytest.mark.timeout(240)


@pytest.fixture
def emulator() -> Iterator[RobotEmulator]:
    world = build_world(arena="icra2019", case="1v2")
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
    assert stopped.stderr.count("resume=") + stopped.stdout.count("resume=") == 1  # the hint once, not twice
    kept = pd.read_csv(run_dir / "episodes.csv")
    assert 1 <= len(kept) < 5
    emulator.bring_back()
    resumed = run_train([f"resume={run_dir}"], timeout=180)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes["phase"]) == ["train"] * 5 + ["test"]
    assert list(episodes["episode"]) == [0, 1, 2, 3, 4, 0]
    assert episodes.iloc[: len(kept)].equals(kept)  # the finished episodes are kept as they were


def test_a_robot_that_fails_before_the_first_episode_leaves_nothing_behind(run_train, tmp_path: Path, emulator) -> None:
    """A failed first reset used to leave empty CSVs and a resume hint that failed the same way; now it is a
    set-up failure like a failed connect: exit 3, no run dir, no resume hint."""
    run_dir = tmp_path / "run"
    emulator.faults.no_pose = True  # localisation is not running
    stopped = run_train(ros_args(emulator, run_dir, train_episodes=2, algo="random"), timeout=120)
    assert stopped.returncode == 3, stopped.stderr[-3000:]
    assert "no pose on /amcl_pose" in stopped.stderr and "nothing was recorded" in stopped.stderr
    assert "resume=" not in stopped.stderr
    assert not run_dir.exists()
    gone = run_train([*ros_args(emulator, run_dir, 2, "random"), "backend.port=1"], timeout=120)  # no bridge
    assert gone.returncode == 3 and "nothing was recorded" in gone.stderr and not run_dir.exists()


def test_nav2_against_a_ros1_bridge_stops_at_once_with_the_bridges_words(run_train, tmp_path: Path) -> None:
    """It used to wait goal_timeout_s + 5 s per move, count every move failed, and exit 0."""
    world = build_world(arena="icra2019", case="1v2")
    with RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, bridge="ros1") as emu:
        args = ros_args(emu, tmp_path / "run", train_episodes=2, algo="random")
        args = [a for a in args if not a.startswith("backend=")] + ["backend=ros_nav2"]
        result = run_train(args, timeout=120)
    assert result.returncode == 3, result.stderr[-3000:]
    # the first mismatch found: ROS 2 type names on a ROS 1 bridge, in rosbridge's own words
    assert "is not a valid type string" in result.stderr and "use a ROS 1 preset" in result.stderr
    assert not (tmp_path / "run").exists()


def test_resume_follows_the_robot_to_a_new_address(train_cli, tmp_path: Path, emulator, capsys) -> None:
    """The robot drops off the network and comes back on another port: resume= takes the new connection keys,
    and nothing that changes what is learnt."""
    run_dir = tmp_path / "run"
    emulator.faults.drop_after_goals = 12  # after the first episode
    emulator.faults.down_s = float("inf")
    assert train_cli(ros_args(emulator, run_dir, train_episodes=3, algo="random")) == 3
    kept = pd.read_csv(run_dir / "episodes.csv")
    assert 1 <= len(kept) < 3
    capsys.readouterr()
    assert train_cli([f"resume={run_dir}", "algo.lr=0.1"]) == 2  # the learning problem stays the run's own
    assert "only ['output.', 'torch_threads', 'torch_flush_denormal'] and, for a real robot" in capsys.readouterr().err
    world = build_world(arena="icra2019", case="1v2")
    with RobotEmulator(world, SimParams(), EmulatorFaults(), time_scale=1000.0, publish_hz=50.0) as moved:
        new_address = [f"backend.port={moved.port}", "backend.host=localhost", "backend.reconnect_budget_s=5"]
        assert train_cli([f"resume={run_dir}", *new_address]) == 0
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes["phase"]) == ["train"] * 3 + ["test"]
    assert episodes.iloc[: len(kept)].equals(kept)
    assert "resuming with a new connection: backend.port=" in capsys.readouterr().out


def test_connection_keys_on_resume_apply_to_real_robots_only(train_cli, tmp_path: Path, capsys) -> None:
    run_dir = tmp_path / "run"
    assert train_cli(["algo=random", "train.episodes=1", "eval.episodes=0", f"hydra.run.dir={run_dir}"]) == 0
    capsys.readouterr()
    assert train_cli([f"resume={run_dir}", "backend.port=9091"]) == 2
    assert "apply to a real robot (backend.kind = ros); this run's backend is sim" in capsys.readouterr().err
