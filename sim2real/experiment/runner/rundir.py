"""Who may write a run dir, and whether it already holds a run: :func:`claim_run_dir`, the one refusal of train,
eval, resume and sweeps.

A run dir is refused (:class:`RunDirRefused`, nothing touched) when another process holds it, when a fresh start
would overwrite a run it holds, or when it cannot be a run dir at all (a file, or a folder this process cannot
write). One process per run dir: an OS-level lock (``fcntl.flock`` through ``filelock``) held for the run's life. The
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
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from sim2real.experiment.runformat.layout import SETUP_FILES, RunDir
from sim2real.experiment.runformat.tables import finished_rows


class RunDirRefused(RuntimeError):
    """The run dir may not be written by this process; nothing in it was touched. The message says why and what to
    do instead."""


class RunDirInUse(RunDirRefused):
    """Another process holds the run dir's lock; the message names it."""


class RunExists(RunDirRefused):
    """A fresh start into a run dir that already holds a run (it would be overwritten); nothing was changed."""


class RunDirUnwritable(RunDirRefused):
    """The run dir is a file, or lies on a read-only file system, or this process may not write it."""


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


def unwritable(path: Path) -> str:
    """Why ``path`` cannot become or be a run dir that this process writes ("" when it can).

    It must be a directory (or not exist yet) and the directory it is in, or the nearest one that exists, must be
    writable: a file in the way, a read-only file system (EROFS) and missing permissions are named here, before
    Hydra or the run writes anything.
    """
    path = Path(os.path.abspath(path))
    if path.exists() and not path.is_dir():
        return f"{path} is a file, not a directory"
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        return f"{existing} is a file, so {path} cannot be created"
    if not os.access(existing, os.W_OK | os.X_OK):
        try:
            read_only = os.statvfs(existing).f_flag & os.ST_RDONLY
        except OSError:
            read_only = False
        why = "is on a read-only file system" if read_only else "is not writable by this user"
        return f"{existing} {why}" + ("" if existing == path else f", so {path} cannot be created")
    return ""


@contextmanager
def claim_run_dir(run_dir: Path, *, resume: bool = False) -> Iterator[None]:
    """Hold ``run_dir`` for the block, refusing what must not be written: the one check of train, eval, resume and
    sweeps (re-entrant: the runner claims again inside the CLI's claim). A refusal changes nothing in the run dir
    (the lock file aside, which names its holder).

    Raises:
        RunDirUnwritable: ``run_dir`` is a file or cannot be written.
        RunDirInUse: another live process holds it.
        RunExists: a fresh start (``resume`` False) into a run dir that holds a run.
    """
    if why := unwritable(run_dir):
        raise RunDirUnwritable(f"{why}; a run dir must be a folder this process can write. Nothing was changed")
    run_dir.mkdir(parents=True, exist_ok=True)
    with hold_run_dir(run_dir):
        if not resume and (held := recorded_run(run_dir)):
            raise RunExists(
                f"{run_dir} already holds a run ({held}); continue it with resume={run_dir}, or choose another "
                "hydra.run.dir. Nothing was changed"
            )
        yield


def check_run_dir(run_dir: Path, *, resume: bool = False) -> None:
    """:func:`claim_run_dir` and let go at once, creating nothing: the check before Hydra writes into a run dir.

    Raises:
        RunDirRefused: as :func:`claim_run_dir`.
    """
    if why := unwritable(run_dir):
        raise RunDirUnwritable(f"{why}: choose another run dir (hydra.run.dir=...). Nothing was changed")
    if Path(run_dir).is_dir():
        with claim_run_dir(run_dir, resume=resume):
            pass


def new_folders(run_dir: Path) -> list[Path]:
    """``run_dir`` and those of its parents that do not exist yet, deepest first: what creating it would add (and
    what :func:`discard_unrecorded` removes again, when empty)."""
    path, created = Path(os.path.abspath(run_dir)), []
    while not path.exists() and path.parent != path:
        created.append(path)
        path = path.parent
    return created


def recorded_run(run_dir: Path) -> str:
    """What ``run_dir`` already holds of a run ("" for nothing): finished episode rows or a checkpoint."""
    run_dir = Path(run_dir)
    episodes, checkpoint = RunDir(run_dir).episodes_csv, RunDir(run_dir).checkpoint
    if checkpoint.is_file():
        return f"{checkpoint.name} and {finished_rows(episodes)} finished episode(s)"
    if rows := finished_rows(episodes):
        return f"{rows} finished episode(s) in {episodes.name}"
    return ""


def discard_unrecorded(run_dir: Path, *, created: Sequence[Path] = (), extra: Sequence[str] = ()) -> None:
    """Remove what a fresh run wrote before it recorded anything (a config error, a stop signal, a robot unavailable
    or a full disk before the first episode finished). Only the files such a run writes (and the ``extra`` names, a
    program's own) are removed, and only while it recorded nothing; then the folders in ``created``
    (:func:`new_folders`: the dated folders Hydra made for it), each only when empty."""
    if recorded_run(run_dir):
        return
    for name in (*SETUP_FILES, *extra):
        with contextlib.suppress(OSError):  # a read-only or vanished dir: nothing more to remove
            (run_dir / name).unlink(missing_ok=True)
    for folder in (RunDir(run_dir).config_yaml.parent, run_dir, *created):
        with contextlib.suppress(OSError):  # something else is in it: leave it
            folder.rmdir()
