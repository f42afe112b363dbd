"""Algorithm name (``algo.name`` in the config) -> module implementing it.

Each module defines ``Params`` (a dataclass: the schema of ``conf/algo/<name>.yaml``) and
``make_agent(params, env, seed) -> Agent``. Modules are imported only when their algorithm is chosen.
"""

from __future__ import annotations

import importlib
from types import ModuleType

ALGORITHMS: dict[str, str] = {
    "random": "sim2real.agents.random_agent",
    "dqn": "sim2real.agents.dqn",
    "pilco": "sim2real.agents.pilco.agent",
}


def algorithm_module(name: str) -> ModuleType:
    """The module implementing algorithm ``name``; a clear error for unknown names."""
    if name not in ALGORITHMS:
        raise KeyError(f"algo.name = {name!r} is unknown; available: {sorted(ALGORITHMS)}")
    return importlib.import_module(ALGORITHMS[name])
