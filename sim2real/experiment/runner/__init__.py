"""The one episode loop, clock, CSV writer and checkpointer that every algorithm and backend goes through.

``sim2real.apps.train`` builds the objects from the config; :func:`run_training` runs them. Names are imported
lazily, so importing a light submodule does not import torch.
"""

from importlib import import_module
from typing import Any

_EXPORTS = {
    "EpisodeResult": "sim2real.experiment.runner.episode",
    "run_episode": "sim2real.experiment.runner.episode",
    "RunSpec": "sim2real.experiment.runner.run",
    "RunStopped": "sim2real.experiment.runner.run",
    "run_training": "sim2real.experiment.runner.run",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'sim2real.experiment.runner' has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name]), name)
