"""Who may write a run dir, and whether it already holds a run.

One process per run dir: an OS-level lock (``fcntl.flock`` through ``filelock``) held for the run's life. The
kernel releases the lock when its process ends in any way (SIGKILL and power loss included), so a lock file
left behind by a dead process is stale by construction: the next process simply takes it. While a run holds the
lock, ``<run dir>/.run.lock`` names the holder (pid, host, start time, command) for the refusal message.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from sim2real.experiment.runformat.layout import SETUP_FILES, RunDir
from sim2real.experiment.runformat.tables import finished_rows


class RunDirInUse(RuntimeError):
    """Another process holds the run dir's lock; the message names it."""


def _holder(lock_path: Path) -> str:
    """Who holds the lock, as the holder wrote it (best effort: the file may be mid-write)."""
    try:
        info = json.loads(lock_path.read_text(encoding="utf-8"))
        return f"pid {info['pid']} on {info['host']}, since {info['since']}: {info['command']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that has not written its name yet"


@contextmanager
def hold_run_dir(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir``'s lock for the block (re-entrant within this process).

    Raises:
        RunDirInUse: another live process holds it; nothing in the run dir was touched.
    """
    # one FileLock per absolute path: flock locks an open file, so a second handle in this process would conflict
    lock_path = RunDir(Path(os.path.abspath(run_dir))).lock
    lock = FileLock(lock_path, timeout=0, is_singleton=True)
    try:
        lock.acquire()
    except Timeout:
        raise RunDirInUse(
            f"{run_dir} is in use by another sim2real-train process ({_holder(lock_path)}); wait for it to finish "
            "or stop it first"
        ) from None
    try:
        if lock.lock_counter == 1:
            since = time.strftime("%Y-%m-%d %H:%M:%S")
            info = {"pid": os.getpid(), "host": socket.gethostname(), "since": since, "command": " ".join(sys.argv)}
            lock_path.write_text(json.dumps(info) + "\n", encoding="utf-8")
        yield
    finally:
        lock.release()


def recorded_run(run_dir: Path) -> str:
    """What ``run_dir`` already holds of a run ("" for nothing): finished episode rows or a checkpoint."""
    run_dir = Path(run_dir)
    episodes, checkpoint = RunDir(run_dir).episodes_csv, RunDir(run_dir).checkpoint
    if checkpoint.is_file():
        return f"{checkpoint.name} and {finished_rows(episodes)} finished episode(s)"
    if rows := finished_rows(episodes):
        return f"{rows} finished episode(s) in {episodes.name}"
    return ""


def discard_unrecorded(run_dir: Path) -> None:
    """Remove what a fresh run wrote before it recorded anything (a config error, a robot unavailable before the
    first episode finished). Only the files such a run writes are removed, and only while it recorded nothing."""
    if recorded_run(run_dir):
        return
    for name in SETUP_FILES:
        (run_dir / name).unlink(missing_ok=True)
    for folder in (RunDir(run_dir).config_yaml.parent, run_dir):
        with contextlib.suppress(OSError):  # something else is in it: leave it
            folder.rmdir()
