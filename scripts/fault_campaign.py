"""Rerun the fault campaign against the command-line programs as a user meets them, and count what went wrong.

Every case runs the real console programs in a fresh sandbox folder (its own ``outputs/``):

- **bad input**: a bad config value, map, run dir, resume or script argument. It must exit non-zero, print no
  traceback, and leave nothing new in the sandbox (no run dir, no empty dated folders).
- **kill and resume**: SIGKILL mid-run (``--kills`` times), then ``resume=``: the rows must equal an uninterrupted
  run's with the same seed (all columns but the measured clocks).
- **stop signals**: SIGTERM, SIGHUP and SIGINT mid-move against ``sim2real-emulator --hang-goals``: the goal must
  be cancelled within 1 s, the exit code be 128 + the signal, the finished episodes kept and the run resumable.
- **concurrent starts**: two processes started together on one run dir: one runs, the other is refused (exit 2);
  two sweeps into one sweep dir: every job runs once, and each sweep's exit code and report cover its own jobs.
- **disk full / read-only**: a tiny tmpfs (mounted when this process may mount; otherwise the cases are skipped and
  say so): the first checkpoint failing leaves nothing and the run starts again, a later one resumes exactly, a
  read-only run dir is refused.

Prints one JSON line per case and a summary line (``"summary": ...``) with the counts; exit status 1 when any case
failed. Takes 15-30 min on two shared cores: run it under ``nice``.

    nice -n 10 .venv/bin/python scripts/fault_campaign.py               # everything
    nice -n 10 .venv/bin/python scripts/fault_campaign.py --only bad    # the bad inputs only (about 10 min)
    .venv/bin/python scripts/fault_campaign.py --list                   # the cases, nothing run
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

PROG = "fault_campaign.py"
ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
TRAIN = [PY, "-c", "from sim2real.apps.train import main; main()"]
EVAL = [PY, "-c", "from sim2real.apps.eval import main; main()"]
EMULATOR = [PY, "-c", "import sys; from sim2real.apps.emulator.cli import main; sys.exit(main())"]
PLOT = [PY, "-c", "from sim2real.apps.plot import main; main()"]
TIMED = ["compute_s", "exec_s", "wall_s", "reset_s"]
DQN = ["algo=dqn", "algo.hidden_sizes=[16,16]", "algo.buffer_size=500", "output.progress=false"]
ENV = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONUNBUFFERED": "1"}


@dataclass
class Result:
    case: str
    kind: str
    ok: bool
    detail: dict[str, object] = field(default_factory=dict)


def run(argv: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)


def tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


@contextlib.contextmanager
def sandbox() -> Iterator[Path]:
    folder = Path(tempfile.mkdtemp(prefix="sim2real-campaign-"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# ------------------------------------------------------------------------------------- fixtures of bad inputs
def fixtures(folder: Path) -> dict[str, str]:
    """Files the bad inputs point at: a finished run, a run with a garbage config, maps that are not maps."""
    finished = folder / "finished"
    done = run([*TRAIN, "algo=random", "train.episodes=1", "eval.episodes=0", f"hydra.run.dir={finished}"], folder)
    assert done.returncode == 0, done.stderr[-2000:]
    garbage = folder / "garbage_run"
    shutil.copytree(finished, garbage)
    (garbage / ".hydra" / "config.yaml").write_bytes(b"\xff\xfe: [unclosed")
    (folder / "a_file").write_text("not a dir\n")
    (folder / "empty_dir").mkdir()
    (folder / "bad.yaml").write_text("image: [unclosed\n")
    (folder / "noimage.yaml").write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (folder / "picture.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
    return {"finished": str(finished), "garbage": str(garbage), "file": str(folder / "a_file"),
            "dir": str(folder / "empty_dir")}  # fmt: skip


def bad_inputs(f: dict[str, str]) -> list[tuple[str, list[str]]]:
    """(name, argv) of every bad input; ``f``: :func:`fixtures`."""
    train = [
        "algo.lr=-0.1", "algo.lr=nan", "algo.lr=inf", "algo.lr=1e308", "algo.lr=fast", "algo.eps_train=1.5",
        "algo.gamma=2", "algo.hidden_sizes=[a]", "algo.hidden_sizes=[0]", "algo.foo=1", "+algo.foo=1",
        "algo.buffer_size=0", "algo.buffer_size=100000000000", "algo.batch_size=0", "train.episodes=0",
        "train.episodes=-5", "eval.episodes=-1", "seed=abc", "seed=-1", "seed=18446744073709551617",
        "torch_threads=0", "torch_threads=100000", "output.progress=maybe", "output.log_every=-1",
        "backend.real_time_factor=0", "backend.real_time_factor=nan", "backend.nav_failure_prob=2",
        "backend.lidar.beams=many", "backend.lidar.beams=2", "backend.lidar.range_max=nan", "backend.stop_noise=inf",
        "backend.refused_move_s=-1", "case.target=5", "case.start=[0.5]", "case.start=[0.5,nan]",
        "case.episode_length=0", "case.enemies=[[4.5,1.0,90.0],[4.7,1.0,90.0]]", "arena.cell_size=-1",
        "arena.cell_size=nan", "arena.cell_size=0.001", "detection.min_points=1", "detection.max_radius=nan",
        "algo=nope", "case=nope", "backend=nope", "gap=nope", "transfer.mode=finetune", "transfer.mode=zero_shot",
        "transfer.source=/nonexistent", "task=nope",
    ]  # fmt: skip

    def short(override: str) -> list[str]:  # one training episode, unless the override sets the count itself
        return [] if override.startswith("train.episodes") else ["train.episodes=1"]

    cases = [(f"train {o}", [*TRAIN, "algo=dqn", *short(o), o]) for o in train]
    pilco = ["algo.model_lr=10", "algo.policy_lr=1e308", "algo.particles=1", "algo.dropout=1.0", "algo.compile=maybe"]
    cases += [(f"train pilco {o}", [*TRAIN, "algo=pilco", o, "train.episodes=1"]) for o in pilco]
    ros = ["backend.settle_s=1e10", "backend.port=0", "backend.port=70000", "backend.goal_retries=1000000",
           "backend.host=", "backend.navigation=ros3", "backend.pose_type=geometry_msgs/Pose",
           "backend.port=1"]  # fmt: skip
    cases += [(f"train ros {o}", [*TRAIN, "algo=random", "backend=ros", o, "train.episodes=1"]) for o in ros]
    maps = ["/dev/zero", f["dir"], "bad.yaml", "noimage.yaml", "picture.png", "/nonexistent.yaml", "a_file"]
    cases += [(f"train map {m}", [*TRAIN, "algo=random", "arena=rosmap", f"arena.map_yaml={m}"]) for m in maps]
    cases += [
        ("train rosmap without map", [*TRAIN, "algo=random", "arena=rosmap"]),
        ("resume= empty", [*TRAIN, "resume="]),
        ("resume=nope", [*TRAIN, "resume=nope"]),
        ("resume=<file>", [*TRAIN, f"resume={f['file']}"]),
        ("resume=<dir without config>", [*TRAIN, f"resume={f['dir']}"]),
        ("resume=<garbage config>", [*TRAIN, f"resume={f['garbage']}"]),
        ("resume with algo.lr", [*TRAIN, f"resume={f['finished']}", "algo.lr=0.1"]),
        ("resume with case", [*TRAIN, f"resume={f['finished']}", "case=1v1"]),
        ("resume sim run with backend.port", [*TRAIN, f"resume={f['finished']}", "backend.port=9091"]),
        ("resume with -m", [*TRAIN, "-m", f"resume={f['finished']}"]),
        ("resume with torch_threads=100000", [*TRAIN, f"resume={f['finished']}", "torch_threads=100000"]),
        ("fresh run into a finished run", [*TRAIN, "algo=random", f"hydra.run.dir={f['finished']}"]),
        ("run dir is a file", [*TRAIN, "algo=random", f"hydra.run.dir={f['file']}"]),
        ("sweep dir is a file", [*TRAIN, "-m", "algo=random", "seed=0,1", f"hydra.sweep.dir={f['file']}"]),
        ("sweep of bad jobs", [*TRAIN, "-m", "algo=random", "train.episodes=1", "eval.episodes=0", "seed=-1,-2"]),
        ("eval without run=", [*EVAL, "backend=twin"]),
        ("eval run=nope", [*EVAL, "run=nope"]),
        ("eval run=<file>", [*EVAL, f"run={f['file']}"]),
        ("eval run=<dir without config>", [*EVAL, f"run={f['dir']}"]),
        ("eval run=<garbage config>", [*EVAL, f"run={f['garbage']}"]),
        ("eval backend=nope", [*EVAL, f"run={f['finished']}", "backend=nope"]),
        ("eval eval.episodes=-1", [*EVAL, f"run={f['finished']}", "eval.episodes=-1"]),
        ("eval torch_threads=100000", [*EVAL, f"run={f['finished']}", "torch_threads=100000"]),
        ("emulator --host 8.8.8.8", [*EMULATOR, "--host", "8.8.8.8", "--port", "0"]),
        ("emulator --time-scale 0", [*EMULATOR, "--time-scale", "0", "--port", "0"]),
        ("emulator --nan-fraction 2", [*EMULATOR, "--nan-fraction", "2", "--port", "0"]),
        ("emulator --lidar-mount-yaw nan", [*EMULATOR, "--lidar-mount-yaw", "nan", "--port", "0"]),
        ("emulator --robot ros", [*EMULATOR, "--robot", "ros", "--port", "0"]),
        ("plot nope", [*PLOT, "nope"]),
    ]
    scripts = [
        ("gap_survey.py", ["--gaps", "bogus"]), ("gap_survey.py", ["--set", "range_noise=nan"]),
        ("gap_survey.py", ["--set", "nokey=1"]), ("gap_survey.py", ["--set", "oops"]),
        ("gap_survey.py", ["--fields", "0"]), ("gap_survey.py", ["--cases", "1v9", "--dry-run"]),
        ("bench_ros_faults.py", ["--port", "1", "--measure", "refused"]),
        ("bench_ros_faults.py", ["--port", "99999", "--measure", "refused"]),
        ("bench_ros_faults.py", ["--measure", "refused", "--moves", "0"]),
        ("bench_launchers.py", ["--compare", "nope1", "nope2"]), ("bench_launchers.py", ["--seeds", "0"]),
        ("bench_launchers.py", ["--algo", "nope", "--dry-run"]),
        ("fault_campaign.py", ["--only", "nope"]),
    ]  # fmt: skip
    cases += [(f"{name} {' '.join(a)}", [PY, str(ROOT / "scripts" / name), *a]) for name, a in scripts]
    return cases


def check_bad_inputs(selected: Callable[[str], bool], only: str = "") -> list[Result]:
    results = []
    with sandbox() as folder:
        f = fixtures(folder)
        for name, argv in bad_inputs(f):
            if not selected("bad"):
                break
            if only not in name:
                continue
            before = tree(folder)
            done = run(argv, folder, timeout=240)
            output = done.stdout + done.stderr
            new = sorted(tree(folder) - before)
            last = next((line for line in reversed(done.stderr.strip().splitlines()) if line.strip()), "")
            ok = done.returncode != 0 and "Traceback" not in output and not new
            detail = {"rc": done.returncode, "traceback": "Traceback" in output, "left": new[:3], "said": last[:240]}
            results.append(Result(name, "bad input", ok, detail))
            print(json.dumps(vars(results[-1])), flush=True)
    return results


# ------------------------------------------------------------------------------------- kill and resume
def wait_rows(csv: Path, rows: int, process: subprocess.Popen, timeout: float = 300) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if csv.is_file() and csv.read_text().count("\n") >= rows + 1:
            return True
        time.sleep(0.01)
    return False


def same_rows(a: Path, b: Path) -> bool:
    left, right = pd.read_csv(a / "episodes.csv"), pd.read_csv(b / "episodes.csv")
    return left.drop(columns=TIMED).equals(right.drop(columns=TIMED))


def check_kills(count: int) -> list[Result]:
    results = []
    runs = [("dqn", [*DQN, "train.episodes=6", "eval.episodes=2"]), ("random", ["algo=random", "train.episodes=6"])]
    with sandbox() as folder:
        for algo, args in runs:
            reference = folder / f"{algo}_reference"
            assert run([*TRAIN, *args, "seed=7", f"hydra.run.dir={reference}"], folder).returncode == 0
            for i in range(count):
                run_dir = folder / f"{algo}_killed_{i}"
                process = subprocess.Popen([*TRAIN, *args, "seed=7", f"hydra.run.dir={run_dir}"], cwd=folder,
                                           env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
                wait_rows(run_dir / "episodes.csv", 1 + i % 4, process)
                time.sleep(0.05 * (i % 3))  # mid-episode, mid-row, mid-checkpoint: wherever it lands
                process.send_signal(signal.SIGKILL)
                process.wait(timeout=30)
                resumed = run([*TRAIN, f"resume={run_dir}"], folder)
                ok = resumed.returncode == 0 and same_rows(run_dir, reference)
                results.append(Result(f"SIGKILL {algo} #{i}", "kill and resume", ok, {"rc": resumed.returncode}))
                print(json.dumps(vars(results[-1])), flush=True)
    return results


# ------------------------------------------------------------------------------------- stop signals on a robot
def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextlib.contextmanager
def emulator(*flags: str) -> Iterator[int]:
    port = free_port()
    process = subprocess.Popen([*EMULATOR, "--port", str(port), "--time-scale", "1000", *flags], env=ENV,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert process.stdout is not None and "serving rosbridge" in process.stdout.readline()
        yield port
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


class GoalStatus:
    """The robot's ``/move_base/status`` as its operator sees it: one rosbridge client, the newest status list."""

    def __init__(self, port: int) -> None:
        import roslibpy

        self.ros = roslibpy.Ros("127.0.0.1", port)
        self.ros.run(timeout=10)
        self.latest: tuple[float, list[int]] = (0.0, [])
        self.topic = roslibpy.Topic(self.ros, "/move_base/status", "actionlib_msgs/GoalStatusArray")
        self.topic.subscribe(self._on_status)

    def _on_status(self, msg: dict) -> None:
        self.latest = (time.monotonic(), [int(s["status"]) for s in msg.get("status_list", [])])

    def active_since(self, since: float) -> bool | None:
        """Whether a goal is active (status 1) in the newest list received after ``since`` (None: none yet)."""
        when, statuses = self.latest
        return None if when <= since else 1 in statuses

    def close(self) -> None:
        self.topic.unsubscribe()
        self.ros.close()


def check_signals(rounds: int) -> list[Result]:
    """SIGTERM, SIGHUP and SIGINT mid-move on a robot whose goals never finish until cancelled."""
    results = []
    with sandbox() as folder:
        for i, signum in enumerate([signal.SIGTERM, signal.SIGHUP, signal.SIGINT] * rounds):
            with emulator("--hang-goals") as port:
                status = GoalStatus(port)
                run_dir = folder / f"run_{i}"
                args = ["algo=random", "backend=ros", f"backend.port={port}", "backend.settle_s=0",
                        "train.episodes=2", "eval.episodes=0", f"hydra.run.dir={run_dir}"]  # fmt: skip
                process = subprocess.Popen([*TRAIN, *args], cwd=folder, env=ENV, stdout=subprocess.PIPE,
                                           stderr=subprocess.PIPE, text=True)  # fmt: skip
                deadline = time.monotonic() + 120
                while time.monotonic() < deadline and process.poll() is None and not status.active_since(0.0):
                    time.sleep(0.01)
                process.send_signal(signum)
                sent = time.monotonic()
                while status.active_since(sent) is not False and time.monotonic() - sent < 10:
                    time.sleep(0.005)
                stopped_s = status.latest[0] - sent  # the first status after the signal without an active goal
                out, err = process.communicate(timeout=120)
                status.close()
            ok = stopped_s < 1.0 and process.returncode == 128 + signum and "Traceback" not in out + err
            ok = ok and not run_dir.exists()  # stopped in the first episode: nothing recorded, nothing left
            name = signal.Signals(signum).name
            detail = {"rc": process.returncode, "robot_stopped_s": round(stopped_s, 3), "left": run_dir.exists()}
            results.append(Result(f"{name} mid-move #{i // 3}", "stop signal", ok, detail))
            print(json.dumps(vars(results[-1])), flush=True)
    return results


# ------------------------------------------------------------------------------------- concurrent starts
def ran_jobs(code: int, err: str, jobs: int) -> list[int] | None:
    """The jobs a sweep says it ran: all of them for exit 0, the report's list for exit 2 (None: neither)."""
    if code == 0:
        return list(range(jobs))
    said = re.search(r"\((?:job\(s\) ([\d, ]+) ran|no job ran)\)", err)
    if code != 2 or said is None:
        return None
    return [int(j) for j in said.group(1).split(",")] if said.group(1) else []


def check_concurrent(rounds: int) -> list[Result]:
    results = []
    with sandbox() as folder:
        for i in range(rounds):
            run_dir = folder / f"shared_{i}"
            argv = [*TRAIN, *DQN, "train.episodes=3", "eval.episodes=0", f"hydra.run.dir={run_dir}"]
            both = [subprocess.Popen(argv, cwd=folder, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True) for _ in range(2)]  # fmt: skip
            codes = sorted(p.wait(timeout=600) for p in both)
            for p in both:
                p.communicate()
            rows = len(pd.read_csv(run_dir / "episodes.csv")) if (run_dir / "episodes.csv").is_file() else 0
            ok = codes == [0, 2] and rows == 3
            results.append(Result(f"two starts on one run dir #{i}", "concurrent", ok, {"rc": codes, "rows": rows}))
            print(json.dumps(vars(results[-1])), flush=True)
        for i in range(rounds):
            sweep = folder / f"sweep_{i}"
            argv = [*TRAIN, "-m", "algo=random", "train.episodes=2", "eval.episodes=0", "seed=0,1,2,3",
                    f"hydra.sweep.dir={sweep}"]  # fmt: skip
            both = [subprocess.Popen(argv, cwd=folder, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True) for _ in range(2)]  # fmt: skip
            outputs = [p.communicate(timeout=600) for p in both]
            jobs = sorted(sweep.glob("*/episodes.csv"))
            once = len(jobs) == 4 and all(len(pd.read_csv(j)) == 2 for j in jobs)
            ran = [ran_jobs(p.returncode, err, 4) for p, (_, err) in zip(both, outputs, strict=True)]
            # each sweep reports its own jobs: together they ran every job exactly once
            together = sorted(job for jobs_ran in ran for job in (jobs_ran or []))
            consistent = all(r is not None for r in ran) and together == [0, 1, 2, 3]
            detail = {"rc": [p.returncode for p in both], "jobs": len(jobs), "ran": ran}
            results.append(Result(f"two sweeps into one sweep dir #{i}", "concurrent", once and consistent, detail))
            print(json.dumps(vars(results[-1])), flush=True)
    return results


# ------------------------------------------------------------------------------------- full and read-only disks
@contextlib.contextmanager
def tmpfs(size: str, *, read_only: bool = False) -> Iterator[Path | None]:
    folder = Path(tempfile.mkdtemp(prefix="sim2real-tmpfs-"))
    options = f"size={size}" + (",ro" if read_only else "")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True)
    try:
        yield folder if mounted.returncode == 0 else None
    finally:
        if mounted.returncode == 0:
            subprocess.run(["umount", str(folder)], capture_output=True)
        with contextlib.suppress(OSError):
            folder.rmdir()


def check_disks() -> list[Result]:
    results = []
    dqn = [*DQN, "algo.buffer_size=20000", "train.episodes=4", "eval.episodes=0", "seed=3"]
    with sandbox() as folder:
        reference = folder / "reference"
        assert run([*TRAIN, *dqn, f"hydra.run.dir={reference}"], folder).returncode == 0
        size = (reference / "checkpoint.pt").stat().st_size
        for name, room in (("first checkpoint", size // 2), ("a later checkpoint", int(size * 1.6))):
            with tmpfs(f"{room + 64 * 1024}") as disk:
                if disk is None:
                    results.append(Result(f"disk full at {name}", "disk", True, {"skipped": "cannot mount tmpfs"}))
                    continue
                run_dir = disk / "run"
                stopped = run([*TRAIN, *dqn, f"hydra.run.dir={run_dir}"], folder)
                moved = folder / f"moved_{len(results)}"
                if run_dir.exists():
                    shutil.copytree(run_dir, moved)  # onto a roomy disk
            kept = moved.exists()  # a run dir is left only when an episode was recorded
            left_tmp = kept and (moved / ".checkpoint.pt.tmp").exists()
            again = run([*TRAIN, f"resume={moved}"] if moved.exists() else [*TRAIN, *dqn, f"hydra.run.dir={moved}"],
                        folder)  # fmt: skip
            ok = stopped.returncode == 3 and "Traceback" not in stopped.stdout + stopped.stderr and not left_tmp
            ok = ok and again.returncode == 0 and same_rows(moved, reference)
            ok = ok and kept == (name != "first checkpoint")
            detail: dict[str, object] = {"rc": stopped.returncode, "then": again.returncode, "kept_dir": kept}
            results.append(Result(f"disk full at {name}", "disk", ok, detail))
            print(json.dumps(vars(results[-1])), flush=True)
        with tmpfs("1m", read_only=True) as disk:
            if disk is None:
                results.append(Result("read-only run dir", "disk", True, {"skipped": "cannot mount tmpfs"}))
            else:
                refused = run([*TRAIN, "algo=random", f"hydra.run.dir={disk / 'run'}"], folder)
                ok = refused.returncode == 2 and "read-only file system" in refused.stderr
                results.append(Result("read-only run dir", "disk", ok, {"rc": refused.returncode}))
                print(json.dumps(vars(results[-1])), flush=True)
    return results


KINDS = ("bad", "kill", "signal", "concurrent", "disk")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", default=[], help=f"run only these kinds: {', '.join(KINDS)}")
    parser.add_argument("--kills", type=int, default=5, help="SIGKILLs per algorithm")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of the signal and concurrency cases")
    parser.add_argument("--list", action="store_true", help="list the bad inputs and the other cases, run nothing")
    parser.add_argument("--case", default="", help="bad inputs: only those whose name contains this text")
    args = parser.parse_args(argv)
    if bad := [k for k in args.only if k not in KINDS]:
        parser.error(f"--only {bad[0]}: one of {', '.join(KINDS)}")
    if args.kills < 0 or args.rounds < 0:
        parser.error("--kills and --rounds must not be negative")
    if args.list:
        with sandbox() as folder:
            placeholders = {k: str(folder / k) for k in ("finished", "garbage", "file", "dir")}
            names = [name for name, _ in bad_inputs(placeholders)]
        print(json.dumps({"bad_inputs": len(names), "names": names, "kinds": KINDS}))
        return 0

    def selected(kind: str) -> bool:
        return not args.only or kind in args.only

    began = time.monotonic()
    results: list[Result] = []
    checks: list[tuple[str, Callable[[], list[Result]]]] = [
        ("bad", lambda: check_bad_inputs(selected, args.case)),
        ("kill", lambda: check_kills(args.kills)),
        ("signal", lambda: check_signals(args.rounds)),
        ("concurrent", lambda: check_concurrent(args.rounds)),
        ("disk", check_disks),
    ]
    for kind, check in checks:
        if selected(kind):
            results += check()
    bad = [r for r in results if r.kind == "bad input"]
    stops = [float(str(r.detail["robot_stopped_s"])) for r in results if "robot_stopped_s" in r.detail]
    summary = {
        "cases": len(results), "failed": [r.case for r in results if not r.ok],
        "bad_inputs": len(bad), "tracebacks": sum(bool(r.detail.get("traceback")) for r in bad),
        "exit_0_on_bad_input": sum(r.detail.get("rc") == 0 for r in bad),
        "left_behind": sum(bool(r.detail.get("left")) for r in bad),
        "kills_resumed_exactly": f"{sum(r.ok for r in results if r.kind == 'kill and resume')}/"
        f"{sum(r.kind == 'kill and resume' for r in results)}",
        "robot_stopped_s_max": max(stops) if stops else None,
        "wall_s": round(time.monotonic() - began, 1),
    }  # fmt: skip
    print(json.dumps({"summary": summary}), flush=True)
    return 1 if summary["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
