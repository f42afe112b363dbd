"""The arena: field bounds, known obstacles and zones, all in the map frame (metres).

An :class:`Arena` is immutable. It is built either from a YAML description (``conf/arena/*.yaml``, obstacles as
rectangles) or from a ROS map_server map (:func:`sim2real.world.rosmap.load_ros_map`), so a team can use the map
of its own field. Everything downstream (grid, ray casting, detection, plots) only sees this object.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from sim2real.world.geometry import Rect


class ArenaError(ValueError):
    """A bad arena, map or case description; the message names the offending field and value."""


@dataclass(frozen=True)
class Arena:
    """A rectangular field with axis-aligned obstacles.

    Attributes:
        name: a label for logs and plots.
        bounds: the free interior of the perimeter wall, map frame, metres; outside it is wall.
        obstacles: known obstacles (walls inside the field, barriers), map frame.
        zones: named marked areas (start, buff, supply zones), map frame; they do not block anything.
    """

    name: str
    bounds: Rect
    obstacles: tuple[Rect, ...]
    zones: tuple[Rect, ...] = field(default_factory=tuple)

    @property
    def width(self) -> float:
        """Extent along x, metres."""
        return self.bounds.x_max - self.bounds.x_min

    @property
    def height(self) -> float:
        """Extent along y, metres."""
        return self.bounds.y_max - self.bounds.y_min

    def zone(self, name: str) -> Rect:
        """The zone called ``name``."""
        for zone in self.zones:
            if zone.name == name:
                return zone
        raise ArenaError(f"arena {self.name!r} has no zone {name!r}; zones: {[z.name for z in self.zones]}")

    @cached_property
    def rect_array(self) -> np.ndarray:
        """Obstacles as an (k, 4) array of x_min, y_min, x_max, y_max (for vectorised tests)."""
        return np.array([[r.x_min, r.y_min, r.x_max, r.y_max] for r in self.obstacles], dtype=float).reshape(-1, 4)

    def in_field(self, x: np.ndarray | float, y: np.ndarray | float, margin: float = 0.0) -> np.ndarray:
        """Whether points lie at least ``margin`` metres inside the perimeter wall."""
        return self.bounds.inflated(-margin).contains(x, y) if margin > 0 else self.bounds.contains(x, y)

    def in_obstacle(self, x: np.ndarray | float, y: np.ndarray | float, margin: float = 0.0) -> np.ndarray:
        """Whether points lie inside some obstacle grown by ``margin`` metres (vectorised)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        r = self.rect_array
        inside = (
            (x[..., None] >= r[:, 0] - margin)
            & (x[..., None] <= r[:, 2] + margin)
            & (y[..., None] >= r[:, 1] - margin)
            & (y[..., None] <= r[:, 3] + margin)
        )
        return np.asarray(inside.any(axis=-1))


def translated(arena: Arena, dx: float, dy: float) -> Arena:
    """The same arena moved by (dx, dy) metres: bounds, obstacles and zones (e.g. a ROS map into the field frame)."""

    def move(rect: Rect) -> Rect:
        return Rect(rect.x_min + dx, rect.y_min + dy, rect.x_max + dx, rect.y_max + dy, rect.name)

    return Arena(
        name=arena.name,
        bounds=move(arena.bounds),
        obstacles=tuple(move(r) for r in arena.obstacles),
        zones=tuple(move(z) for z in arena.zones),
    )


def in_field_frame(arena: Arena, offset: tuple[float, float] | None = None) -> Arena:
    """``arena`` (e.g. a ROS map, in its map frame) in the field frame: moved back by ``offset`` (map frame = field
    frame + offset, metres), or, with None, so that the inner corner of its perimeter wall (the lower-left corner
    of its free interior) is the origin, which is how the field frame is defined."""
    dx, dy = offset if offset is not None else (arena.bounds.x_min, arena.bounds.y_min)
    return translated(arena, -float(dx), -float(dy)) if dx or dy else arena


def _rect_from_list(values: object, where: str) -> Rect:
    if not isinstance(values, list | tuple) or len(values) != 4:
        raise ArenaError(f"{where} must be [x_min, y_min, x_max, y_max] in metres, got {values!r}")
    try:
        x_min, y_min, x_max, y_max = (float(v) for v in values)
        return Rect(x_min, y_min, x_max, y_max, name=where.rsplit(".", 1)[-1])
    except (TypeError, ValueError) as err:
        raise ArenaError(f"{where} = {values!r}: {err}") from err


def arena_from_spec(
    name: str,
    size: list[float] | tuple[float, float],
    obstacles: Mapping[str, list[float]],
    zones: Mapping[str, list[float]] | None = None,
    key: str = "arena",
) -> Arena:
    """Build an arena from the plain values of an ``conf/arena/*.yaml`` description.

    Args:
        name: label of the arena.
        size: [x extent, y extent] of the field interior in metres; the origin is its lower-left corner.
        obstacles: obstacle name -> [x_min, y_min, x_max, y_max] in metres.
        zones: zone name -> [x_min, y_min, x_max, y_max] in metres.
        key: config path used in error messages.
    """
    if len(size) != 2 or min(float(s) for s in size) <= 0:
        raise ArenaError(f"{key}.size must be two positive lengths in metres, got {list(size)!r}")
    bounds = Rect(0.0, 0.0, float(size[0]), float(size[1]), name="field")
    rects = tuple(_rect_from_list(v, f"{key}.obstacles.{k}") for k, v in obstacles.items())
    for rect in rects:
        if not bounds.overlaps(rect):
            raise ArenaError(f"{key}.obstacles.{rect.name} = {rect} lies outside the {size} m field")
    zone_rects = tuple(_rect_from_list(v, f"{key}.zones.{k}") for k, v in (zones or {}).items())
    return Arena(name=name, bounds=bounds, obstacles=rects, zones=zone_rects)
