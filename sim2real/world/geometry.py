"""Plane geometry in the map frame: axis-aligned and oriented rectangles, points, segments.

Units are metres and radians. The map frame has x along the long (8 m) side of the field and y up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

#: overlaps shallower than this (metres, measured along the separating direction) count as touching, not
#: overlapping: both :meth:`Rect.overlaps` and :func:`convex_polygons_overlap` use it, so they agree on shapes that
#: meet up to rounding
OVERLAP_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle [x_min, x_max] x [y_min, y_max] in metres, map frame."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float
    name: str = ""

    def __post_init__(self) -> None:
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ValueError(
                f"rectangle {self.name or ''} has non-positive size: "
                f"x {self.x_min:.6g}..{self.x_max:.6g}, y {self.y_min:.6g}..{self.y_max:.6g}"
            )

    def __str__(self) -> str:
        """``O4 (x 3.5..4.5 m, y 2.375..2.625 m)``: rounded to 1 µm, the name first when there is one."""
        extent = f"(x {self.x_min:.6g}..{self.x_max:.6g} m, y {self.y_min:.6g}..{self.y_max:.6g} m)"
        return f"{self.name} {extent}" if self.name else extent

    @property
    def centre(self) -> tuple[float, float]:
        return (0.5 * (self.x_min + self.x_max), 0.5 * (self.y_min + self.y_max))

    def inflated(self, margin: float) -> Rect:
        """The rectangle grown by ``margin`` metres on every side."""
        return Rect(self.x_min - margin, self.y_min - margin, self.x_max + margin, self.y_max + margin, self.name)

    def contains(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Whether points lie inside or on the border (vectorised over x, y)."""
        return (
            (np.asarray(x) >= self.x_min)
            & (np.asarray(x) <= self.x_max)
            & (np.asarray(y) >= self.y_min)
            & (np.asarray(y) <= self.y_max)
        )

    def overlaps(self, other: Rect) -> bool:
        """Whether the interiors of two rectangles intersect by more than :data:`OVERLAP_TOLERANCE_M` along both axes
        (touching edges, up to rounding, do not count)."""
        depth_x = min(self.x_max, other.x_max) - max(self.x_min, other.x_min)
        depth_y = min(self.y_max, other.y_max) - max(self.y_min, other.y_min)
        return depth_x > OVERLAP_TOLERANCE_M and depth_y > OVERLAP_TOLERANCE_M

    def corners(self) -> np.ndarray:
        """Corners counter-clockwise from (x_min, y_min), shape (4, 2)."""
        return np.array(
            [
                [self.x_min, self.y_min],
                [self.x_max, self.y_min],
                [self.x_max, self.y_max],
                [self.x_min, self.y_max],
            ]
        )


def box_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a ``length`` x ``width`` box centred at (x, y), its length along ``yaw``."""
    half = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * [0.5 * length, 0.5 * width]
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s], [s, c]])
    return half @ rotation.T + [x, y]


def points_in_convex_polygon(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Whether points (n, 2) lie inside a convex counter-clockwise polygon (k, 2); border counts."""
    edges = np.roll(corners, -1, axis=0) - corners
    rel = points[:, None, :] - corners[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= -1e-12, axis=1)


def convex_polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons given as corner arrays (k, 2) in metres: whether they overlap by
    more than :data:`OVERLAP_TOLERANCE_M` along every edge normal (touching, up to rounding, does not count)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1).astype(float)
        length = np.linalg.norm(normals, axis=1)
        normals = normals[length > 0] / length[length > 0, None]  # unit normals: the depth is in metres
        proj_a = a @ normals.T
        proj_b = b @ normals.T
        depth = np.minimum(proj_a.max(axis=0), proj_b.max(axis=0)) - np.maximum(proj_a.min(axis=0), proj_b.min(axis=0))
        if np.any(depth <= OVERLAP_TOLERANCE_M):
            return False
    return True


@dataclass(frozen=True)
class Boxes:
    """Oriented boxes for ray casting: centres (k, 2) and half extents (k, 2) in metres, yaw (k,) in radians.

    A ray that starts inside a box (the field itself, seen from within) reports where it leaves the box.
    """

    centre: np.ndarray
    half: np.ndarray
    yaw: np.ndarray

    @classmethod
    def from_rects(cls, rects: Sequence[Rect]) -> Boxes:
        """Axis-aligned rectangles as boxes."""
        centre = np.array([r.centre for r in rects], dtype=float).reshape(-1, 2)
        half = np.array([[0.5 * (r.x_max - r.x_min), 0.5 * (r.y_max - r.y_min)] for r in rects]).reshape(-1, 2)
        return cls(centre, half, np.zeros(len(rects)))

    @classmethod
    def from_corners(cls, corners: Sequence[np.ndarray]) -> Boxes:
        """Boxes from corner arrays (4, 2) in :func:`box_corners` order."""
        c = np.asarray(corners, dtype=float).reshape(-1, 4, 2)
        length_edge, width_edge = c[:, 0] - c[:, 1], c[:, 1] - c[:, 2]
        half = 0.5 * np.stack([np.linalg.norm(length_edge, axis=1), np.linalg.norm(width_edge, axis=1)], axis=1)
        return cls(c.mean(axis=1), half, np.arctan2(length_edge[:, 1], length_edge[:, 0]))

    @classmethod
    def from_poses(cls, poses: Sequence[Any], size: tuple[float, float]) -> Boxes:
        """Boxes of ``size`` (length along yaw, width) metres centred at ``poses``."""
        centre = np.array([[p.x, p.y] for p in poses], dtype=float).reshape(-1, 2)
        half = np.tile(0.5 * np.asarray(size, dtype=float), (len(poses), 1))
        return cls(centre, half, np.array([p.yaw for p in poses], dtype=float))

    def __add__(self, other: Boxes) -> Boxes:
        return Boxes(
            np.concatenate([self.centre, other.centre]),
            np.concatenate([self.half, other.half]),
            np.concatenate([self.yaw, other.yaw]),
        )

    def __len__(self) -> int:
        return int(self.centre.shape[0])

    @cached_property
    def ray_table(self) -> np.ndarray:
        """The boxes as the ray caster reads them, computed once: (7, k) C-contiguous float64 rows cos(yaw),
        sin(yaw), centre x, centre y, half length, half width, bounding-circle radius (metres). Read-only."""
        rows = [np.cos(self.yaw), np.sin(self.yaw), self.centre[:, 0], self.centre[:, 1], *self.half.T]
        table = np.ascontiguousarray(np.stack([*rows, np.hypot(*self.half.T)]), dtype=float).reshape(7, -1)
        table.setflags(write=False)
        return table
