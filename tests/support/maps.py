"""The shared real map (the RoboRTS ICRA 2019 map_server map), read where it lies: in ``shared/maps/`` beside the
project or beside one of the folders above it (a worktree sits a level deeper). Tests that need it skip when it is
not there (a clean clone elsewhere)."""

from __future__ import annotations

from pathlib import Path

import pytest

_ROOT = Path(__file__).resolve().parents[2]


def _find_shared_map() -> Path | None:
    for folder in _ROOT.parents:
        candidate = folder / "shared" / "maps" / "icra2019.yaml"
        if candidate.is_file():
            return candidate
    return None


#: the real map, or None when it is not beside the project
SHARED_MAP = _find_shared_map()
needs_map = pytest.mark.skipif(SHARED_MAP is None, reason="the shared ICRA 2019 map is not beside the project")
