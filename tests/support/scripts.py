"""The project's scripts (``scripts/<name>.py``) loaded as modules, so that tests call their functions."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def load_script(name: str, *, register: bool = False) -> ModuleType:
    """A fresh module of ``scripts/<name>.py``; ``register`` also puts it in ``sys.modules`` under ``name`` (what a
    process pool needs to pickle the script's functions)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    if register:
        sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
