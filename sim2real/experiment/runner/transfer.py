"""Policy transfer: finding a trained run and handing its final agent to a new run (fine-tune or zero-shot).

The agent moves through the Agent protocol only (``state_dict`` of the source's last checkpoint, then
``load_state_dict`` on a freshly built agent of the same algorithm), so any algorithm that checkpoints can be
transferred: DQL continues with its weights, optimiser and replay buffer; Deep PILCO with its model, policy and
data set. A source must have finished its training phase (its checkpoint is then the final agent).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim2real.experiment.runformat.checkpoint import load_checkpoint
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.runconfig import RunConfigError, read_run_config

#: how deep a folder of runs is searched for the source of a job
_SEARCH_DEPTH = 4


class TransferError(ValueError):
    """A transfer source that cannot be used; the message names ``transfer.source`` and the reason."""


@dataclass(frozen=True)
class SourceRun:
    """A trained run a transfer starts from.

    Attributes:
        path: its run directory.
        config: its resolved ``.hydra/config.yaml``.
        agent_state: the agent's ``state_dict()`` after its last training episode.
    """

    path: Path
    config: dict[str, Any]
    agent_state: dict[str, Any]

    def name(self, section: str) -> str:
        """``config[section]["name"]`` (``algo``, ``case``, ``backend``)."""
        value = self.config.get(section)
        return str(value.get("name")) if isinstance(value, dict) else str(value)


def run_config(run_dir: Path) -> dict[str, Any] | None:
    """The resolved config of a run dir (:func:`~sim2real.experiment.runformat.runconfig.read_run_config`), or
    None when ``run_dir`` holds no readable ``.hydra/config.yaml``."""
    try:
        return read_run_config(run_dir)
    except RunConfigError:
        return None


def config_problem(run_dir: Path) -> str:
    """Why :func:`run_config` finds no config in ``run_dir``, in words: no such dir, no config file, a config that
    cannot be read, is not YAML, not a mapping or cannot be resolved ("" when it is readable)."""
    try:
        read_run_config(run_dir)
    except RunConfigError as err:
        return str(err)
    return ""


def _matches(config: dict[str, Any], algo: str, case: str, seed: int) -> bool:
    sections = [config.get(key) for key in ("algo", "case")]
    names = [s.get("name") if isinstance(s, dict) else None for s in sections]
    return names == [algo, case] and config.get("seed") == seed


def find_source_run(source: str | Path, *, algo: str, case: str, seed: int, exclude: Path | None = None) -> Path:
    """The run dir ``source`` names: itself when it is a run dir, else the one run below it (searched
    ``_SEARCH_DEPTH`` levels deep) with this ``algo``, ``case`` and ``seed``; ``exclude`` (the new run's own dir)
    never counts.

    Raises:
        TransferError: ``source`` does not exist, or holds no such run, or several.
    """
    root = Path(source).expanduser()
    if not root.is_dir():
        raise TransferError(f"transfer.source = {str(source)!r} is not a directory")
    if RunDir(root).config_yaml.is_file():
        return root
    found = []
    for depth in range(1, _SEARCH_DEPTH + 1):
        for candidate in sorted(root.glob("/".join(["*"] * depth))):
            own = exclude is not None and candidate.resolve() == Path(exclude).resolve()
            config = run_config(candidate) if candidate.is_dir() and not own else None
            if config is not None and _matches(config, algo, case, seed):
                found.append(candidate)
    if len(found) != 1:
        what = "no run" if not found else f"{len(found)} runs ({', '.join(str(f) for f in found[:4])})"
        raise TransferError(
            f"transfer.source = {str(source)!r} holds {what} with algo.name = {algo}, case.name = {case} and "
            f"seed = {seed}; name the run dir itself"
        )
    return found[0]


def load_source_run(run_dir: Path) -> SourceRun:
    """The config and final agent state of a trained run.

    Raises:
        TransferError: no config, no checkpoint, or training has not finished.
    """
    config = run_config(run_dir)
    if config is None:
        raise TransferError(f"transfer.source = {str(run_dir)!r}: {config_problem(run_dir)}")
    try:
        checkpoint = load_checkpoint(run_dir)
    except (OSError, RuntimeError, EOFError, ValueError) as err:
        raise TransferError(f"transfer.source = {str(run_dir)!r}: its checkpoint cannot be read: {err}") from err
    if checkpoint is None:
        raise TransferError(f"transfer.source = {str(run_dir)!r} has no checkpoint.pt: it never finished an episode")
    position = checkpoint["position"]
    if position.phase == "train":
        raise TransferError(
            f"transfer.source = {str(run_dir)!r} stopped in training (next: train episode {position.episode}); "
            f"finish it first: sim2real-train resume={run_dir}"
        )
    return SourceRun(run_dir, config, checkpoint["agent"])


def hand_over(agent: Any, source: SourceRun, *, algo: str) -> None:
    """Load the source's final agent into ``agent`` (built for this run, algorithm ``algo``).

    Raises:
        TransferError: the source is another algorithm, or its agent does not fit this one (network sizes).
    """
    if source.name("algo") != algo:
        raise TransferError(
            f"transfer.source = {str(source.path)!r} holds a {source.name('algo')} agent; this run is algo.name = "
            f"{algo}: pass algo={source.name('algo')} (and the source's algo settings)"
        )
    try:
        agent.load_state_dict(source.agent_state)
    except (RuntimeError, KeyError, ValueError, TypeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise TransferError(
            f"transfer.source = {str(source.path)!r}: its {algo} agent does not fit this run's algo settings "
            f"({first}); use the source's algo settings"
        ) from err
