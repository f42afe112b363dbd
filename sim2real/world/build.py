"""Assembling the world of one experiment (arena, case, grid) from config values, with validation."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim2real.core.checks import one_of, pair, positive, require, within
from sim2real.world.arena import Arena, ArenaError, arena_from_spec, in_field_frame
from sim2real.world.case import Case, check_case_in_arena
from sim2real.world.grid import Grid, GridAlign
from sim2real.world.rosmap import load_ros_map


@dataclass
class ArenaParams:
    """An arena description (``conf/arena/*.yaml``), field frame: origin at the inner corner of the perimeter wall,
    x along the long side, y up, metres; rectangles are ``[x_min, y_min, x_max, y_max]``.
    """

    name: str = "icra2019"  #: the arena's name
    size: list[float] = field(default_factory=lambda: [8.0, 5.0])  #: the field's interior [x, y], m (map_yaml: unused)
    #: side of a decision-grid cell, m (1.0: the 8 x 5 grid of the 1 m zones; one move is then about 10 s)
    cell_size: float = 1.0
    #: a ROS map_server YAML whose walls and obstacles replace ``size`` and ``obstacles``; null = the lists here
    map_yaml: str | None = None
    #: with ``map_yaml``: the map's frame is the field frame shifted by this [x, y], m; null: the map's inner wall
    #: corner (the lower-left corner of its free interior) becomes the origin (the RoboRTS map: 0.10, 0.10)
    map_offset: list[float] | None = field(default_factory=lambda: [0.0, 0.0])
    #: [x, y] of the lower-left corner of cell (0, 0), m; null = derived from the field (``grid_align``)
    grid_origin: list[float] | None = None
    #: [n_rows, n_cols] of the decision grid; null = as many whole cells as fit
    grid_shape: list[int] | None = None
    #: where a derived grid sits on the field: centred, or from the field's lower-left corner
    grid_align: GridAlign = GridAlign.centre
    grid_slack: float = 0.0  #: a field up to this fraction of a cell short still gets the cell
    robot_size: list[float] = field(default_factory=lambda: [0.60, 0.45])  #: footprint [length along x, width], m
    enemy_size: list[float] = field(default_factory=lambda: [0.60, 0.45])  #: enemy box [length, width], m
    obstacles: dict[str, list[float]] = field(default_factory=dict)  #: name -> rectangle, m (map_yaml: unused)
    zones: dict[str, list[float]] = field(default_factory=dict)  #: name -> rectangle, m (start, buff, supply zones)

    def __post_init__(self) -> None:
        positive("arena.cell_size", self.cell_size)
        for key in ("robot_size", "enemy_size"):
            value = list(getattr(self, key))
            require(
                len(value) == 2 and all(v > 0 for v in value),
                f"arena.{key} = {value} must be [length, width] in metres, both positive",
            )
        for key in ("map_offset", "grid_origin"):
            pair(f"arena.{key}", getattr(self, key), "[x, y] in metres", optional=True)
        shape = self.grid_shape
        require(
            shape is None or (len(shape) == 2 and all(n >= 1 for n in shape)),
            f"arena.grid_shape = {None if shape is None else list(shape)} must be [n_rows, n_cols], both at least 1",
        )
        one_of("arena.grid_align", self.grid_align, GridAlign)
        within("arena.grid_slack", self.grid_slack, 0.0, 1.0, open_high=True)


@dataclass(frozen=True)
class World:
    """Arena, case and decision grid of one experiment."""

    arena: Arena
    case: Case
    grid: Grid
    robot_size: tuple[float, float]
    enemy_size: tuple[float, float]


def make_arena(params: ArenaParams) -> Arena:
    """The arena from its rectangles, or from a ROS map (in the field frame, see ``map_offset``) with ``map_yaml``."""
    if params.map_yaml:
        arena = load_ros_map(params.map_yaml, name=params.name)
        offset = None if params.map_offset is None else (float(params.map_offset[0]), float(params.map_offset[1]))
        return in_field_frame(arena, offset)
    return arena_from_spec(params.name, params.size, params.obstacles, params.zones)


def make_grid(arena: Arena, params: ArenaParams, extra_boxes: tuple = ()) -> Grid:
    """The decision grid of ``arena`` as ``params`` places it (see :class:`ArenaParams`)."""
    return Grid(
        arena,
        params.cell_size,
        (float(params.robot_size[0]), float(params.robot_size[1])),
        tuple(extra_boxes),
        origin=None if params.grid_origin is None else (float(params.grid_origin[0]), float(params.grid_origin[1])),
        cells=None if params.grid_shape is None else (int(params.grid_shape[0]), int(params.grid_shape[1])),
        align=params.grid_align,
        slack=float(params.grid_slack),
    )


def make_world(arena_params: ArenaParams, case: Case) -> World:
    """Build and check the world: the start must be a free cell, enemies on the field and off obstacles."""
    arena = make_arena(arena_params)
    enemy_size = (float(arena_params.enemy_size[0]), float(arena_params.enemy_size[1]))
    robot_size = (float(arena_params.robot_size[0]), float(arena_params.robot_size[1]))
    check_case_in_arena(case, arena, enemy_size)
    grid = make_grid(arena, arena_params, tuple(case.enemy_boxes(enemy_size)))
    start_cell = grid.cell_of(*case.start)
    if not grid.is_free(start_cell):
        where = (
            f"which is blocked for a {robot_size[0]} x {robot_size[1]} m robot in"
            if grid.in_grid(start_cell)
            else "which lies outside"
        )
        raise ArenaError(
            f"case.start = {list(case.start)} falls in cell {start_cell}, {where} {grid.describe()} "
            "(arena.grid_origin, arena.grid_shape and arena.grid_slack place the grid)"
        )
    return World(arena, case, grid, robot_size, enemy_size)
