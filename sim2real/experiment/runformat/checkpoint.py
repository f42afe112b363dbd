"""The checkpoint of a run (``<run dir>/checkpoint.pt``): its contents, written atomically after every episode
(on a simulator at most every ``output.checkpoint_every_s`` seconds when that is set).

A checkpoint holds everything needed to continue exactly where the last finished episode left off: the agent's
``state_dict()`` (weights, optimiser, replay buffer or data set, its own generators), the python / numpy / torch
global generators, the environment's generator, the position in the run (phase, next episode), the cumulative
clocks, and the byte sizes of ``episodes.csv``, ``steps.csv`` and ``diagnostics.jsonl`` at that point (rows
written after it are dropped on resume). The file is written with ``torch.save`` and read with
``torch.load(weights_only=False)``: it holds pickled Python objects, so load only checkpoints you trust.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.tables import writing

FORMAT_VERSION = 1
_PAYLOAD_KEYS = ("format", "position", "agent", "rng")


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used (unreadable, truncated, not a sim2real checkpoint, another run's)."""


@dataclass
class RunPosition:
    """Where a run stands after its last finished episode.

    Attributes:
        phase: ``train`` or ``test``: the phase of the next episode (``done`` when the run has finished).
        episode: index of the next episode within ``phase``.
        wall_s: cumulative compute_s + exec_s since training began, seconds.
        compute_s: cumulative compute time, seconds.
        exec_s: cumulative execution time, seconds.
        episodes_bytes: size of episodes.csv after the last finished episode.
        steps_bytes: size of steps.csv after the last finished episode.
        diagnostics_bytes: size of diagnostics.jsonl after the last finished episode.
    """

    phase: str = "train"
    episode: int = 0
    wall_s: float = 0.0
    compute_s: float = 0.0
    exec_s: float = 0.0
    episodes_bytes: int = 0
    steps_bytes: int = 0
    diagnostics_bytes: int = 0


def save_checkpoint(
    run_dir: Path,
    position: RunPosition,
    agent_state: dict[str, Any],
    rng: dict[str, Any],
    labels: dict[str, Any] | None = None,
) -> Path:
    """Write the checkpoint atomically (serialised in memory, written to a temporary file, fsync, rename); returns
    its path.

    ``labels`` (algo, case, backend, seed) identify the run, so that a checkpoint copied into another run's
    directory is refused on resume.

    Raises:
        RunFileWriteError: the file could not be written (a full disk, a read-only one); the temporary file is
            removed and the previous checkpoint is untouched.
    """
    path, tmp = RunDir(run_dir).checkpoint, RunDir(run_dir).checkpoint_tmp
    import torch

    payload = {"format": FORMAT_VERSION, "position": asdict(position), "agent": agent_state, "rng": rng}
    if labels is not None:
        payload["labels"] = dict(labels)
    buffer = io.BytesIO()
    torch.save(payload, buffer)  # in memory first: a failed write is a plain OSError, never a torch error
    try:
        with writing(tmp), tmp.open("wb") as file:
            file.write(buffer.getbuffer())
            file.flush()
            os.fsync(file.fileno())
        with writing(path):
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(run_dir: Path) -> dict[str, Any] | None:
    """The checkpoint of ``run_dir`` (``position`` as a :class:`RunPosition`), or None when there is none yet.

    Raises:
        CheckpointError: the file exists but is empty, truncated, garbage, of another format or not a sim2real
            checkpoint; the message names the file.
    """
    path = RunDir(run_dir).checkpoint
    if not path.is_file():
        return None
    import torch

    try:  # torch.load reports a damaged file in many ways (EOFError, UnpicklingError, RuntimeError, ...)
        payload = torch.load(path, map_location="cpu", weights_only=False)  # written by save_checkpoint
    except Exception as err:
        detail = f"{type(err).__name__}: {str(err).splitlines()[0]}" if str(err) else type(err).__name__
        raise CheckpointError(
            f"{path} cannot be read ({path.stat().st_size} bytes, {detail}): it is empty, truncated or not a "
            "sim2real checkpoint"
        ) from err
    if not isinstance(payload, dict) or any(key not in payload for key in _PAYLOAD_KEYS):
        keys = sorted(payload) if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(f"{path} is not a sim2real checkpoint (it holds {keys}, not {list(_PAYLOAD_KEYS)})")
    if payload.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format {payload.get('format')} is not {FORMAT_VERSION}")
    try:
        payload["position"] = RunPosition(**payload["position"])
    except TypeError as err:
        raise CheckpointError(f"{path}: its run position is not readable ({err})") from err
    return payload
