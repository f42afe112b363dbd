"""One run dir, one run: a second process is refused, a dead one's lock is taken over, a run dir that holds a run
is never overwritten, resume refuses whatever it cannot continue exactly (changing nothing), and one bad job of a
sweep does not stop the others."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import torch
import yaml
from support.cli import start_train_signalled, subprocess_env, wait_until_stopped

from sim2real.experiment.runformat.layout import LOCK as LOCK_NAME
from sim2real.experiment.runner.rundir import RunDirInUse, hold_run_dir

DQN = ["algo=dqn", "algo.hidden_sizes=[16,16]", "seed=4", "eval.episodes=2", "output.progress=false"]


def snapshot(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run dir, for 'nothing was changed' checks (the lock file names its latest holder)."""
    files = (p for p in sorted(run_dir.rglob("*")) if p.is_file() and p.name != LOCK_NAME)
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in files}


@pytest.fixture
def finished_run(train_cli, tmp_path) -> Path:
    run_dir = tmp_path / "run"
    assert train_cli([*DQN, "train.episodes=3", f"hydra.run.dir={run_dir}"]) == 0
    return run_dir


# ------------------------------------------------------------------------------------- the lock
def test_a_second_process_is_refused_and_a_killed_holder_leaves_no_stale_lock(run_train, tmp_path) -> None:
    run_dir = tmp_path / "run"
    # frozen in the third episode, holding the lock however long the others take
    first = start_train_signalled([*DQN, "train.episodes=8"], run_dir, tmp_path, after_step_rows=25,
                                  signum=signal.SIGSTOP)  # fmt: skip
    try:
        wait_until_stopped(first)
        second = run_train([f"resume={run_dir}"], timeout=60)
        again = run_train([*DQN, "train.episodes=5", f"hydra.run.dir={run_dir}"], timeout=60)
    finally:
        first.send_signal(signal.SIGKILL)  # the kernel releases its lock
        first.communicate(timeout=30)
    for refused in (second, again):
        assert refused.returncode == 2, refused.stderr
        assert f"{run_dir} is in use by another sim2real-train process (pid {first.pid}" in refused.stderr
    assert (run_dir / LOCK_NAME).is_file()  # left behind by the killed process: stale, not held
    resumed = run_train([f"resume={run_dir}"], timeout=240)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert not episodes.duplicated(["phase", "episode"]).any() and len(episodes) == 10
    steps = pd.read_csv(run_dir / "steps.csv")
    assert not steps.duplicated(["phase", "episode", "t"]).any() and len(steps) == 100


def test_the_lock_is_reentrant_in_one_process_and_exclusive_across_processes(tmp_path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from sim2real.experiment.runner.rundir import hold_run_dir\n"
         "with hold_run_dir(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(60)",
         str(tmp_path)],
        stdout=subprocess.PIPE, text=True, env=subprocess_env(),
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RunDirInUse, match=rf"pid {holder.pid} on "), hold_run_dir(tmp_path):
            pass
    finally:
        holder.kill()
        holder.wait(timeout=10)
    with hold_run_dir(tmp_path), hold_run_dir(tmp_path):  # re-entrant: run_training inside the CLI's hold
        pass


# ------------------------------------------------------------------------------------- never overwrite a run
def test_a_fresh_run_into_a_dir_that_holds_a_run_is_refused_before_hydra_writes(train_cli, finished_run, capsys):
    before = snapshot(finished_run)
    assert train_cli(["algo=random", "train.episodes=1", f"hydra.run.dir={finished_run}"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert snapshot(finished_run) == before  # .hydra/config.yaml included


def test_a_sweep_into_a_sweep_dir_that_holds_runs_is_refused(train_cli, tmp_path, capsys) -> None:
    sweep = tmp_path / "sweep"
    args = ["-m", "algo=random", "train.episodes=1", "eval.episodes=0", "seed=0,1", f"hydra.sweep.dir={sweep}"]
    assert train_cli(args) == 0
    before = snapshot(sweep)
    assert train_cli(args) == 2
    assert "already holds runs" in capsys.readouterr().err
    assert snapshot(sweep) == before


def test_one_bad_job_of_a_sweep_is_reported_and_the_others_run(train_cli, tmp_path, capsys) -> None:
    sweep = tmp_path / "sweep"
    args = ["-m", "algo=random", "train.episodes=1", "eval.episodes=0", "seed=0,-1,1", f"hydra.sweep.dir={sweep}"]
    assert train_cli(args) == 2
    err = capsys.readouterr().err
    assert "1 job(s) of this sweep were skipped (job(s) 0, 2 ran)" in err
    assert "job 1 (" in err and "seed = -1 must lie in" in err
    jobs = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert jobs == ["0_random_1v2_sim_s0", "2_random_1v2_sim_s1"]  # the refused job left nothing behind
    assert all(len(pd.read_csv(sweep / job / "episodes.csv")) == 1 for job in jobs)


# ------------------------------------------------------------------------------------- resume refuses
def test_resume_without_checkpoint_but_with_finished_rows_is_refused(train_cli, finished_run, capsys) -> None:
    (finished_run / "checkpoint.pt").unlink()
    before = snapshot(finished_run)
    assert train_cli([f"resume={finished_run}"]) == 2
    err = capsys.readouterr().err
    assert "checkpoint.pt is missing" in err and "holds 5 finished episode(s)" in err and "Nothing was changed" in err
    assert snapshot(finished_run) == before


def test_resume_without_checkpoint_and_without_finished_episodes_starts_from_the_first(train_cli, tmp_path):
    run_dir = tmp_path / "run"
    assert train_cli([*DQN, "train.episodes=2", f"hydra.run.dir={run_dir}"]) == 0
    reference = pd.read_csv(run_dir / "episodes.csv")
    (run_dir / "checkpoint.pt").unlink()
    header = (run_dir / "episodes.csv").read_text().splitlines()[0] + "\n"
    (run_dir / "episodes.csv").write_text(header)  # killed before the first episode finished
    (run_dir / "steps.csv").write_text((run_dir / "steps.csv").read_text().splitlines()[0] + "\n")
    assert train_cli([f"resume={run_dir}"]) == 0  # exact: nothing had been recorded
    resumed = pd.read_csv(run_dir / "episodes.csv")
    timed = ["compute_s", "wall_s"]
    pd.testing.assert_frame_equal(resumed.drop(columns=timed), reference.drop(columns=timed))


def test_a_kill_between_the_first_row_and_the_first_checkpoint_resumes_exactly(train_cli, tmp_path, capsys):
    """The one row a kill can leave without any checkpoint is dropped, as any row after the last checkpoint."""
    run_dir = tmp_path / "run"
    assert train_cli([*DQN, "train.episodes=2", f"hydra.run.dir={run_dir}"]) == 0
    reference = pd.read_csv(run_dir / "episodes.csv")
    (run_dir / "checkpoint.pt").unlink()
    lines = (run_dir / "episodes.csv").read_text().splitlines(keepends=True)
    (run_dir / "episodes.csv").write_text("".join(lines[:2]))  # the first row written, then killed
    assert train_cli([f"resume={run_dir}"]) == 0
    assert "its checkpoint was not (the run was killed in between): it is dropped" in capsys.readouterr().out
    timed = ["compute_s", "wall_s"]
    resumed = pd.read_csv(run_dir / "episodes.csv")
    pd.testing.assert_frame_equal(resumed.drop(columns=timed), reference.drop(columns=timed))


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        ("delete steps.csv", "steps.csv is missing, but the checkpoint recorded"),
        ("cut episodes.csv", "rows are missing"),
        ("empty checkpoint", "cannot be read (0 bytes"),
        ("truncated checkpoint", "cannot be read"),
        ("garbage checkpoint", "cannot be read"),
        ("foreign checkpoint", "is not a sim2real checkpoint"),
        ("another run's checkpoint", "belongs to another run"),
        ("another algorithm's state", "does not fit this run's agent (algo dqn)"),
        ("garbage config", "is not a readable sim2real config"),
        ("config list", "is not a readable sim2real config"),
    ],
)
def test_resume_refuses_damaged_runs_and_changes_nothing(train_cli, finished_run, capsys, damage, expected):
    checkpoint = finished_run / "checkpoint.pt"
    if damage == "delete steps.csv":
        (finished_run / "steps.csv").unlink()
    elif damage == "cut episodes.csv":
        (finished_run / "episodes.csv").write_bytes((finished_run / "episodes.csv").read_bytes()[:40])
    elif damage == "empty checkpoint":
        checkpoint.write_bytes(b"")
    elif damage == "truncated checkpoint":
        checkpoint.write_bytes(checkpoint.read_bytes()[:1000])
    elif damage == "garbage checkpoint":
        checkpoint.write_bytes(b"\x00\x01garbage" * 100)
    elif damage == "foreign checkpoint":
        torch.save({"weights": [1, 2, 3]}, checkpoint)
    elif damage == "another run's checkpoint":
        payload = torch.load(checkpoint, weights_only=False)
        torch.save({**payload, "labels": {**payload["labels"], "seed": 99}}, checkpoint)
    elif damage == "another algorithm's state":
        payload = torch.load(checkpoint, weights_only=False)
        payload.pop("labels")  # a checkpoint from before labels were stored
        torch.save({**payload, "agent": {"rng": None, "policy": {}}}, checkpoint)
    elif damage == "garbage config":
        (finished_run / ".hydra" / "config.yaml").write_bytes(b"\xff\xfe: [unclosed")
    elif damage == "config list":
        (finished_run / ".hydra" / "config.yaml").write_text(yaml.safe_dump([1, 2]))
    before = snapshot(finished_run)
    assert train_cli([f"resume={finished_run}"]) == 2
    err = capsys.readouterr().err
    assert expected in err, err
    assert "Traceback" not in err
    assert snapshot(finished_run) == before


# ------------------------------------------------------------------------------------- map paths
def test_a_relative_map_path_is_stored_absolute(train_cli, tmp_path, monkeypatch) -> None:
    from sim2real.world.arena import arena_from_spec
    from sim2real.world.rosmap import write_ros_map

    arena = arena_from_spec("field", [8.0, 5.0], {"O1": [3.25, 0.0, 3.5, 1.0]})
    write_ros_map(arena, tmp_path / "maps")
    run_dir = tmp_path / "run"
    args = ["algo=random", "arena=rosmap", "arena.map_yaml=maps/field.yaml", "case=1v1", "train.episodes=1"]
    assert train_cli([*args, "eval.episodes=0", f"hydra.run.dir={run_dir}"]) == 0
    stored = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())["arena"]["map_yaml"]
    assert stored == str(tmp_path / "maps" / "field.yaml")
    monkeypatch.chdir(tmp_path / "maps")  # resuming from elsewhere finds the map
    assert train_cli([f"resume={run_dir}"]) == 0


def test_rosmap_without_a_map_is_refused(run_train, tmp_path) -> None:
    result = run_train(["algo=random", "arena=rosmap", "train.episodes=1", f"hydra.run.dir={tmp_path / 'run'}"])
    assert result.returncode == 2
    assert "arena.map_yaml must be given: arena=rosmap needs arena.map_yaml=<value>" in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_sweep_reports_its_own_jobs_beside_a_sweep_running_into_the_same_dir(train_cli, tmp_path, capsys) -> None:
    """Two sweeps into one sweep dir: a job dir held by the other sweep's process is skipped and reported, the other
    jobs run, and the other sweep's notes are neither reported nor removed (they used to be mixed up: one sweep
    exited 2 listing a job it ran, the other exited 0)."""
    sweep = tmp_path / "sweep"
    held = sweep / "1_random_1v2_sim_s1"
    held.mkdir(parents=True)
    others = sweep / ".sweep_jobs" / "otherhost-1-1"
    others.mkdir(parents=True)
    (others / "000002.skipped.txt").write_text("job 2 of the other sweep\n")
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from sim2real.experiment.runner.rundir import hold_run_dir\n"
         "with hold_run_dir(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(120)", str(held)],
        stdout=subprocess.PIPE, text=True, env=subprocess_env(),
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        args = ["-m", "algo=random", "train.episodes=1", "eval.episodes=0", "seed=0,1,2", f"hydra.sweep.dir={sweep}"]
        assert train_cli(args) == 2
    finally:
        holder.kill()
        holder.wait(timeout=10)
    err = capsys.readouterr().err
    assert "1 job(s) of this sweep were skipped (job(s) 0, 2 ran)" in err
    assert f"job 1 (algo=random train.episodes=1 eval.episodes=0 seed=1): refused: {held} is in use" in err
    assert "the other sweep" not in err and (others / "000002.skipped.txt").is_file()
    assert [len(pd.read_csv(sweep / job / "episodes.csv")) for job in ("0_random_1v2_sim_s0", "2_random_1v2_sim_s2")]
    assert not (held / "episodes.csv").exists()


def test_a_sweep_whose_every_job_is_refused_leaves_no_sweep_dir(train_cli, tmp_path, capsys) -> None:
    sweep = tmp_path / "outputs" / "day" / "sweep"
    args = ["-m", "algo=random", "train.episodes=1", "seed=-1,-2", f"hydra.sweep.dir={sweep}"]
    assert train_cli(args) == 2
    assert "2 job(s) of this sweep were skipped (no job ran)" in capsys.readouterr().err
    assert not (tmp_path / "outputs").exists()
