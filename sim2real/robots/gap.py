"""The reality gap: the field a simulated robot really drives on, drawn once from ``backend.gap.seed``.

:func:`draw_field` turns :class:`~sim2real.robots.gap_params.GapParams` and the nominal world into a
:class:`Field`: the true walls, obstacles (moved, rotated, missing, extra), enemies, LiDAR mount and fixed
biases. The simulator casts its rays in ``Field.scene``, plans on ``Field.nav_grid`` and applies the per-scan and
per-move effects of :mod:`sim2real.robots.gap_effects`; the detector, the decision grid and the agents keep
the nominal arena, as on a real robot.

Frames: everything is in the map (field) frame, metres and radians. The robot believes it is at its true pose
plus the localisation error, so the navigation stack stops it at the goal minus that error.

Each component draws from its own child of ``SeedSequence(seed)``, so changing one std leaves the other draws
as they were. With every value zero the field is the nominal world and nothing is drawn per scan or move.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim2real.robots.gap_params import GapParams
from sim2real.sensing.lidar import LidarSpec
from sim2real.world.arena import Arena, in_field_frame
from sim2real.world.geometry import Boxes, Rect, box_corners, convex_polygons_overlap
from sim2real.world.grid import Grid

_COMPONENTS = ("obstacles", "scale", "missing", "extra", "enemies", "lidar", "localisation", "speed")
_WALL_M = 1.0  #: thickness of the wall boxes that bound the navigation grid to the true field, m


@dataclass(frozen=True)
class LocalisationError:
    """The fixed part of the localisation error: estimate = truth + (dx, dy, dyaw); metres, radians."""

    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0


@dataclass(frozen=True)
class Field:
    """One drawn field.

    Attributes:
        params: the gap it was drawn from (per-scan and per-move settings are read from it).
        scene: ray-casting boxes: the field, its obstacles and extra boxes, then one box per enemy.
        n_static: boxes in ``scene`` before the enemies.
        obstacles: true obstacle corners (k, 4, 2) as built (moved, rotated; missing ones left out).
        extra: corners of the extra boxes (m, 4, 2).
        enemies: true enemy corners (n, 4, 2).
        bounds: the true field interior.
        missing: names of the map obstacles that are not on the field.
        nominal_grid: the decision grid the field was drawn for.
        nav_grid: the nominal grid with every true blocker added, seen from where the robot really stops.
        lidar: the true LiDAR (mount errors applied).
        range_bias_m: added to every range, m.
        localisation: the fixed localisation error.
        speed_factor: true speed / nominal speed.
    """

    params: GapParams
    scene: Boxes
    n_static: int
    obstacles: tuple[np.ndarray, ...]
    extra: tuple[np.ndarray, ...]
    enemies: tuple[np.ndarray, ...]
    bounds: Rect
    missing: tuple[str, ...]
    nominal_grid: Grid
    nav_grid: Grid
    lidar: LidarSpec
    range_bias_m: float
    localisation: LocalisationError
    speed_factor: float

    def record(self) -> dict[str, Any]:
        """The drawn field as plain values (``gap.json`` of a run): what a user would measure on the field."""

        def corners(boxes: tuple[np.ndarray, ...]) -> list:
            return [np.round(b, 4).tolist() for b in boxes]

        b = self.bounds
        return {
            "params": dataclasses.asdict(self.params),
            "field_bounds": [round(v, 4) for v in (b.x_min, b.y_min, b.x_max, b.y_max)],
            "obstacles": corners(self.obstacles),
            "extra_boxes": corners(self.extra),
            "missing_obstacles": list(self.missing),
            "enemies": corners(self.enemies),
            "lidar_mount": [round(v, 5) for v in (self.lidar.mount_x, self.lidar.mount_y, self.lidar.mount_yaw)],
            "range_bias_m": round(self.range_bias_m, 5),
            "localisation_error": [round(v, 5) for v in dataclasses.astuple(self.localisation)],
            "speed_factor": round(self.speed_factor, 5),
            "cells_blocked_on_field": np.argwhere(self.nominal_grid.free & ~self.nav_grid.free).tolist(),
        }


def obstacle_groups(rects: tuple[Rect, ...]) -> list[list[Rect]]:
    """Touching rectangles as one obstacle each (a ROS map decodes one obstacle into several row runs).

    Groups keep the order of their first rectangle in ``rects``, and rectangles keep their order within a group.
    """
    groups: list[list[int]] = []
    for i, rect in enumerate(rects):
        touching = [g for g in groups if any(rect.inflated(1e-6).overlaps(rects[j]) for j in g)]
        merged = sorted([j for g in touching for j in g] + [i])
        groups = [g for g in groups if not any(g is t for t in touching)] + [merged]
    return [[rects[j] for j in g] for g in sorted(groups)]


@dataclass(frozen=True)
class PlacedBoxes:
    """Oriented boxes as the simulator casts rays at them: centres (k, 2), half extents (k, 2), yaws (k,)."""

    centre: np.ndarray
    half: np.ndarray
    yaw: np.ndarray

    def corners(self) -> list[np.ndarray]:
        """Corner arrays (4, 2), one per box."""
        return [
            box_corners(float(c[0]), float(c[1]), float(y), 2 * float(h[0]), 2 * float(h[1]))
            for c, h, y in zip(self.centre, self.half, self.yaw, strict=True)
        ]

    def boxes(self) -> Boxes:
        return Boxes(self.centre, self.half, self.yaw)


def _scaled(points: np.ndarray, centre: np.ndarray, scale: float) -> np.ndarray:
    """Points moved away from ``centre`` by the factor ``scale`` (unchanged, bit for bit, at 1)."""
    return points if scale == 1.0 else centre + scale * (points - centre)


def _rotated(points: np.ndarray, about: np.ndarray, angle: float) -> np.ndarray:
    """Points turned by ``angle`` radians about ``about`` (unchanged, bit for bit, at 0)."""
    if angle == 0.0:
        return points
    c, s = np.cos(angle), np.sin(angle)
    return (points - about) @ np.array([[c, -s], [s, c]]).T + about


def _true_obstacles(
    arena: Arena, params: GapParams, rngs: dict[str, np.random.Generator], scale: float
) -> tuple[PlacedBoxes, tuple[str, ...]]:
    """Each obstacle (a group of touching rectangles) moved and turned rigidly; ``missing_obstacles`` dropped;
    positions scaled about the field centre. Returns the pieces as boxes and the names of the missing ones."""
    groups = obstacle_groups(arena.obstacles)
    draws = rngs["obstacles"].standard_normal((len(groups), 3))
    n_missing = min(params.missing_obstacles, len(groups))
    missing = set(rngs["missing"].choice(len(groups), size=n_missing, replace=False).tolist()) if n_missing else set()
    field_centre = np.array(arena.bounds.centre)
    centres, halves, yaws = [], [], []
    for i, (group, z) in enumerate(zip(groups, draws, strict=True)):
        if i in missing:
            continue
        pieces = np.array([r.centre for r in group], dtype=float)
        group_centre = 0.5 * (
            np.min([[r.x_min, r.y_min] for r in group], 0) + np.max([[r.x_max, r.y_max] for r in group], 0)
        )
        free_x, free_y = _free_axes(group, arena.bounds)
        angle = float(np.deg2rad(params.obstacle_rotation_deg) * z[2]) if free_x and free_y else 0.0
        moved = _rotated(pieces, group_centre, angle)
        if params.obstacle_shift_m:
            moved = moved + params.obstacle_shift_m * z[:2] * [free_x, free_y]
        centres.append(_scaled(moved, field_centre, scale))
        halves.append([[0.5 * (r.x_max - r.x_min), 0.5 * (r.y_max - r.y_min)] for r in group])
        yaws.append(np.full(len(group), angle))
    names = tuple(sorted("+".join(r.name for r in groups[i]) for i in missing))
    if not centres:
        return PlacedBoxes(np.empty((0, 2)), np.empty((0, 2)), np.empty(0)), names
    placed = PlacedBoxes(np.concatenate(centres), np.concatenate(halves).astype(float), np.concatenate(yaws))
    return placed, names


def _free_axes(group: list[Rect], bounds: Rect, tol: float = 1e-6) -> tuple[bool, bool]:
    """Whether an obstacle may move along x and along y: one butted against a perimeter wall stays on it (it
    slides along that wall and does not turn), as barriers on a real field do."""
    x_min, x_max = min(r.x_min for r in group), max(r.x_max for r in group)
    y_min, y_max = min(r.y_min for r in group), max(r.y_max for r in group)
    on_x_wall = x_min <= bounds.x_min + tol or x_max >= bounds.x_max - tol
    on_y_wall = y_min <= bounds.y_min + tol or y_max >= bounds.y_max - tol
    return not on_x_wall, not on_y_wall


def _fits(box: np.ndarray, bounds: Rect, others: list[np.ndarray]) -> bool:
    inside = bool(np.all(bounds.contains(box[:, 0], box[:, 1])))
    return inside and not any(convex_polygons_overlap(box, other) for other in others)


def _extra_boxes(
    params: GapParams, bounds: Rect, keep_clear: list[np.ndarray], rng: np.random.Generator
) -> list[np.ndarray]:
    """``params.extra_boxes`` boxes at uniform positions and yaws, clear of ``keep_clear`` and of each other."""
    boxes: list[np.ndarray] = []
    low, high = (float(v) for v in params.extra_box_size_m)
    for _ in range(params.extra_boxes):
        for _attempt in range(200):
            x, y = rng.uniform([bounds.x_min, bounds.y_min], [bounds.x_max, bounds.y_max])
            length, width = rng.uniform(low, high, size=2)
            box = box_corners(float(x), float(y), float(rng.uniform(0, np.pi)), float(length), float(width))
            if _fits(box, bounds, keep_clear + boxes):
                boxes.append(box)
                break
    return boxes


def _true_enemies(
    enemy_boxes: list[np.ndarray], params: GapParams, rng: np.random.Generator, others: list[np.ndarray], bounds: Rect
) -> list[np.ndarray]:
    """Each enemy (corners (4, 2)) moved and turned by its drawn error; one that would then overlap an obstacle or
    leave the field stays at its case pose."""
    moved = []
    for box in enemy_boxes:
        z = rng.standard_normal(3)
        candidate = _rotated(box, box.mean(axis=0), float(np.deg2rad(params.enemy_rotation_deg) * z[2]))
        if params.enemy_shift_m:
            candidate = candidate + params.enemy_shift_m * z[:2]
        moved.append(candidate if candidate is box or _fits(candidate, bounds, others) else box)
    return moved


def _wall_boxes(bounds: Rect) -> list[np.ndarray]:
    """Boxes just outside ``bounds`` on all four sides (the true perimeter wall, for the navigation grid)."""
    t, b = _WALL_M, bounds
    rects = [
        Rect(b.x_min - t, b.y_min - t, b.x_min, b.y_max + t),
        Rect(b.x_max, b.y_min - t, b.x_max + t, b.y_max + t),
        Rect(b.x_min - t, b.y_min - t, b.x_max + t, b.y_min),
        Rect(b.x_min - t, b.y_max, b.x_max + t, b.y_max + t),
    ]
    return [r.corners() for r in rects]


def draw_field(
    *,
    params: GapParams,
    arena: Arena,
    grid: Grid,
    enemy_boxes: list[np.ndarray],
    lidar: LidarSpec,
    start_xy: tuple[float, float],
) -> Field:
    """Draw the field of ``params`` for the nominal ``arena``, ``grid``, enemies and ``lidar``.

    Args:
        params: the gap.
        arena: the nominal arena (or the map's, with ``params.map_yaml``: its walls and obstacles replace it).
        grid: the nominal decision grid; its enemies are ``enemy_boxes``.
        enemy_boxes: nominal enemy corners (4, 2) each, map frame.
        lidar: the nominal LiDAR.
        start_xy: the start (x, y), m: extra boxes keep clear of the robot there.
    """
    children = np.random.SeedSequence(params.seed).spawn(len(_COMPONENTS))
    rngs = {name: np.random.default_rng(child) for name, child in zip(_COMPONENTS, children, strict=True)}
    world_arena = _map_arena(params) if params.map_yaml else arena
    scale = 1.0 + params.field_scale * float(rngs["scale"].standard_normal())
    centre = np.array(world_arena.bounds.centre)
    b = world_arena.bounds
    (x0, y0), (x1, y1) = _scaled(np.array([[b.x_min, b.y_min], [b.x_max, b.y_max]]), centre, scale)
    bounds = b if scale == 1.0 else Rect(float(x0), float(y0), float(x1), float(y1), "field")
    placed, missing = _true_obstacles(world_arena, params, rngs, scale)
    obstacles = placed.corners()
    scaled_enemies = [
        box if scale == 1.0 else box - box.mean(0) + _scaled(box.mean(0), centre, scale) for box in enemy_boxes
    ]
    enemies = _true_enemies(scaled_enemies, params, rngs["enemies"], obstacles, bounds)
    start = box_corners(float(start_xy[0]), float(start_xy[1]), 0.0, *grid.footprint)
    extra = _extra_boxes(params, bounds, [*obstacles, *enemies, _grown(start)], rngs["extra"])
    z_lidar, z_loc = rngs["lidar"].standard_normal(4), rngs["localisation"].standard_normal(3)
    true_lidar = dataclasses.replace(
        lidar,
        mount_x=lidar.mount_x + params.lidar_offset_m * float(z_lidar[0]),
        mount_y=lidar.mount_y + params.lidar_offset_m * float(z_lidar[1]),
        mount_yaw=lidar.mount_yaw + float(np.deg2rad(params.lidar_yaw_deg) * z_lidar[2]),
    )
    error = _fitting_error(
        LocalisationError(
            params.localisation_bias_m * float(z_loc[0]),
            params.localisation_bias_m * float(z_loc[1]),
            float(np.deg2rad(params.localisation_yaw_bias_deg) * z_loc[2]),
        ),
        start,
        [*obstacles, *enemies, *_wall_boxes(bounds)],
    )
    static = Boxes.from_rects([bounds]) + placed.boxes() + Boxes.from_corners(extra)
    blockers = [*obstacles, *extra, *enemies, *_wall_boxes(bounds)]
    shift = np.array([error.dx, error.dy])
    seen_from_stop = tuple(b + shift for b in blockers)  # the robot stops at the goal minus the error
    # the nominal grid's every placement setting (origin, cells, align, slack) with the true blockers added: the
    # same cells, so the two grids line up cell by cell
    nav_grid = dataclasses.replace(grid, extra_boxes=grid.extra_boxes + seen_from_stop)
    return Field(
        params=params,
        scene=static + Boxes.from_corners(enemies),
        n_static=len(static),
        obstacles=tuple(obstacles),
        extra=tuple(extra),
        enemies=tuple(enemies),
        bounds=bounds,
        missing=missing,
        nominal_grid=grid,
        nav_grid=nav_grid,
        lidar=true_lidar,
        range_bias_m=params.range_bias_m * float(z_lidar[3]),
        localisation=error,
        speed_factor=max(0.2, 1.0 + params.speed_error * float(rngs["speed"].standard_normal())),
    )


def _fitting_error(error: LocalisationError, start: np.ndarray, blockers: list[np.ndarray]) -> LocalisationError:
    """The drawn error, halved until the robot placed at the start (footprint ``start`` minus the error) touches
    nothing: it is localised where it physically stands."""
    for _ in range(8):
        shift = np.array([error.dx, error.dy])
        if not any(convex_polygons_overlap(start - shift, b) for b in blockers):
            return error
        error = LocalisationError(0.5 * error.dx, 0.5 * error.dy, error.dyaw)
    return LocalisationError(0.0, 0.0, error.dyaw)


def _grown(box: np.ndarray, margin: float = 0.3) -> np.ndarray:
    """A box's corners pushed out from its centre by about ``margin`` metres (keep-clear zone)."""
    centre = box.mean(axis=0)
    return centre + (box - centre) * (1.0 + margin / max(float(np.abs(box - centre).max()), 1e-9))


def _map_arena(params: GapParams) -> Arena:
    """The field's walls and obstacles from ``params.map_yaml``, in the field frame."""
    from sim2real.world.rosmap import load_ros_map  # reads files: only for the real-map gap

    offset = None if params.map_offset is None else (float(params.map_offset[0]), float(params.map_offset[1]))
    return in_field_frame(load_ros_map(params.map_yaml or "", name="field map"), offset)
