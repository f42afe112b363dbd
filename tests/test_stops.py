"""SIGTERM and SIGHUP stop a run as Ctrl-C does, against the robot emulator in hang mode (goals that never finish
until cancelled): the goal is cancelled within a second, finished episodes are kept, the message gives the resume
command, the exit code is 128 + the signal's number, and a stop before anything was recorded leaves no run dir."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
from collections.abc import Iterator

import pandas as pd
import pytest
from support.cli import TRAIN, start_train, subprocess_env, wait_for_rows

from sim2real.apps.emulator.faults import EmulatorFaults
from sim2real.apps.emulator.server import RobotEmulator
from sim2real.apps.signals import stop_signals
from sim2real.core.stopping import StopRequested, requested_stop, stop_reason, stop_signals_deferred
from sim2real.experiment.factory import build_world
from sim2real.robots.sim import SimParams

pytestmark = pytest.mark.timeout(240)


@pytest.fixture
def emulator() -> Iterator[RobotEmulator]:
    emu = RobotEmulator(build_world(arena="icra2019", case="1v2"), SimParams(), EmulatorFaults(), time_scale=1000.0)
    emu.start()
    yield emu
    emu.stop()


@pytest.fixture
def sighup_reaches_children() -> Iterator[None]:
    """A child starts with SIGHUP ignored when this process ignores it (a suite started under ``nohup``), and the
    run then keeps ignoring it, by design: nohup's promise. A no-op handler here, which exec resets to the default
    in the child, gives the run a terminal session's SIGHUP whatever started the suite."""
    previous = signal.signal(signal.SIGHUP, lambda signum, frame: None)
    try:
        yield
    finally:
        signal.signal(signal.SIGHUP, previous)


def ros_args(port: int, train_episodes: int) -> list[str]:
    return [
        "algo=random", "case=1v2", "backend=ros", "backend.host=127.0.0.1", f"backend.port={port}",
        "backend.settle_s=0.0", "backend.goal_timeout_s=60", "backend.scan_timeout_s=2.0",
        "backend.pose_timeout_s=2.0", "backend.connect_timeout_s=20", f"train.episodes={train_episodes}",
        "eval.episodes=1", "seed=3", "output.progress=false",
    ]  # fmt: skip


def hanging_goal(emu: RobotEmulator, process: subprocess.Popen, timeout: float = 90) -> str:
    """The id of a goal that has been active for 0.2 s (in hang mode it stays active until cancelled)."""
    deadline, first_seen = time.monotonic() + timeout, {}
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        for goal_id in emu.active_goals():
            since = first_seen.setdefault(goal_id, time.monotonic())
            if time.monotonic() - since > 0.2:
                return goal_id
        time.sleep(0.005)
    pytest.fail("no goal hung")


def stop_and_time(emu: RobotEmulator, process: subprocess.Popen, signum: int) -> tuple[float, str]:
    """Send ``signum``; seconds until the emulator saw the active goal cancelled, and the process's output."""
    process.send_signal(signum)
    sent = time.monotonic()
    while emu.active_goals() and time.monotonic() - sent < 10:
        time.sleep(0.002)
    cancelled_after = time.monotonic() - sent
    out, err = process.communicate(timeout=120)
    return cancelled_after, out + err


def test_sigterm_mid_move_cancels_the_goal_within_a_second_keeps_the_episodes_and_resumes(tmp_path, emulator):
    run_dir = tmp_path / "run"
    process = start_train(ros_args(emulator.port, train_episodes=3), run_dir, tmp_path)
    try:
        wait_for_rows(run_dir / "episodes.csv", 2, process)  # the first episode has finished
        emulator.faults.hang_goals = True
        hanging_goal(emulator, process)
        cancelled_after, output = stop_and_time(emulator, process, signal.SIGTERM)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=30)
    assert cancelled_after < 1.0, output[-3000:]  # the robot stops: kill, timeout, SLURM, docker stop send SIGTERM
    assert process.returncode == 128 + signal.SIGTERM, output[-3000:]
    assert "stopped by SIGTERM" in output and f"Continue with: sim2real-train resume={run_dir}" in output
    assert "Traceback" not in output
    kept = pd.read_csv(run_dir / "episodes.csv")
    assert 1 <= len(kept) < 3
    emulator.faults.hang_goals = False
    resumed = subprocess.run([*TRAIN, f"resume={run_dir}"], cwd=tmp_path, capture_output=True, text=True,
                             timeout=180, env=subprocess_env())  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes["phase"]) == ["train"] * 3 + ["test"]
    assert episodes.iloc[: len(kept)].equals(kept)


def test_sighup_before_the_first_episode_cancels_the_goal_and_leaves_nothing(
    tmp_path, emulator, sighup_reaches_children
):
    """A dropped SSH session during the first episode: the robot stops, nothing was recorded, no run dir (nor the
    dated folders made for it) is left."""
    run_dir = tmp_path / "outputs" / "day" / "run"
    emulator.faults.hang_goals = True  # the first move never finishes
    process = start_train(ros_args(emulator.port, train_episodes=2), run_dir, tmp_path)
    try:
        hanging_goal(emulator, process)
        cancelled_after, output = stop_and_time(emulator, process, signal.SIGHUP)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=30)
    assert cancelled_after < 1.0, output[-3000:]
    assert process.returncode == 128 + signal.SIGHUP, output[-3000:]
    assert "stopped by SIGHUP" in output and "nothing was recorded" in output and "resume=" not in output
    assert not (tmp_path / "outputs").exists()


def test_sigterm_while_connecting_leaves_no_run_dir(tmp_path):
    """A bridge that accepts the connection and never answers: set-up waits in connect when SIGTERM comes."""
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        run_dir = tmp_path / "outputs" / "run"
        process = start_train(ros_args(silent.getsockname()[1], train_episodes=1), run_dir, tmp_path)
        try:
            deadline = time.monotonic() + 90
            while not run_dir.exists() and time.monotonic() < deadline and process.poll() is None:
                time.sleep(0.01)
            time.sleep(1.0)  # in the run's set-up by now (the run dir is made just before it)
            process.send_signal(signal.SIGTERM)
            out, err = process.communicate(timeout=60)
        finally:
            if process.poll() is None:
                process.kill()
                process.communicate(timeout=30)
    assert process.returncode == 128 + signal.SIGTERM, (out + err)[-3000:]
    assert "stopped by SIGTERM" in err and "Traceback" not in out + err
    assert not (tmp_path / "outputs").exists()


def test_a_second_signal_while_stopping_is_reported_not_raised(capsys) -> None:
    with stop_signals("sim2real-train"):
        handler = signal.getsignal(signal.SIGTERM)
        with pytest.raises(StopRequested) as first:
            handler(signal.SIGTERM, None)  # type: ignore[operator]
        handler(signal.SIGINT, None)  # type: ignore[operator]  # cleaning up: not cut short
    assert stop_reason(first.value) == ("stopped by SIGTERM", 143)
    assert "SIGINT: already stopping" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is not handler  # restored


def test_an_ignored_signal_stays_ignored() -> None:
    """nohup ignores SIGHUP: the run must not then stop when the terminal closes."""
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with stop_signals("sim2real-train"):
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
            assert callable(signal.getsignal(signal.SIGTERM))  # the others are handled
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_plain_ctrl_c_keeps_its_exit_code() -> None:
    assert stop_reason(KeyboardInterrupt()) == ("interrupted (Ctrl-C)", 130)
    assert stop_reason(StopRequested(signal.SIGHUP))[1] == 129


def _stop_replaced_by_cleanup_error() -> None:
    """What Hydra's config reader does when a stop lands in ``open``: its ``finally`` raises an error of its own."""
    try:
        raise StopRequested(signal.SIGTERM)
    finally:
        raise UnboundLocalError("cannot access local variable 'f' where it is not associated with a value")


def test_a_stop_that_a_librarys_clean_up_replaced_is_still_found() -> None:
    with pytest.raises(UnboundLocalError) as caught:
        _stop_replaced_by_cleanup_error()
    stop = requested_stop(caught.value)
    assert isinstance(stop, StopRequested) and stop.signum == signal.SIGTERM
    assert requested_stop(ValueError("unrelated")) is None


def test_a_stop_in_set_up_hidden_by_another_error_stops_the_run_and_leaves_no_run_dir(tmp_path, capsys) -> None:
    from sim2real.apps.launch import run_fresh

    run_dir = tmp_path / "outputs" / "run"

    def config():
        _stop_replaced_by_cleanup_error()

    assert run_fresh(config, run_dir, program="sim2real-train") == 128 + signal.SIGTERM
    assert "stopped by SIGTERM while setting up; nothing was recorded" in capsys.readouterr().err
    assert not run_dir.exists()


def test_stop_signals_held_back_in_a_block_are_raised_as_it_ends() -> None:
    import os

    finished = False
    with stop_signals("sim2real-train"), pytest.raises(StopRequested) as stopped, stop_signals_deferred():
        os.kill(os.getpid(), signal.SIGTERM)  # the handler is installed: this stops nothing but the block
        time.sleep(0.05)
        finished = True
    assert finished and stopped.value.signum == signal.SIGTERM
