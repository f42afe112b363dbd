"""Assembling the world of one experiment (arena, case, grid) from config values, with validation."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sim2real.world.arena import Arena, ArenaError, arena_from_spec
from sim2real.world.case import Case, check_case_in_arena
from sim2real.world.grid import Grid
from sim2real.world.rosmap import load_ros_map


@dataclass
class ArenaParams:
    """An arena description (``conf/arena/*.yaml``): see conf/arena/icra2019.yaml for each field."""

    name: str = "icra2019"
    size: list[float] = field(default_factory=lambda: [8.0, 5.0])
    cell_size: float = 1.0
    map_yaml: str | None = None
    robot_size: list[float] = field(default_factory=lambda: [0.60, 0.45])
    enemy_size: list[float] = field(default_factory=lambda: [0.60, 0.45])
    obstacles: dict[str, list[float]] = field(default_factory=dict)
    zones: dict[str, list[float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.cell_size <= 0:
            raise ValueError(f"arena.cell_size = {self.cell_size} must be positive (metres)")
        for key in ("robot_size", "enemy_size"):
            value = list(getattr(self, key))
            if len(value) != 2 or min(value) <= 0:
                raise ValueError(f"arena.{key} = {value} must be [length, width] in metres, both positive")


@dataclass(frozen=True)
class World:
    """Arena, case and decision grid of one experiment."""

    arena: Arena
    case: Case
    grid: Grid
    robot_size: tuple[float, float]
    enemy_size: tuple[float, float]


def make_arena(params: ArenaParams) -> Arena:
    """The arena from its rectangles, or from a ROS map when ``map_yaml`` is set."""
    if params.map_yaml:
        return load_ros_map(params.map_yaml, name=params.name)
    return arena_from_spec(params.name, params.size, params.obstacles, params.zones)


def make_world(arena_params: ArenaParams, case: Case) -> World:
    """Build and check the world: the start must be a free cell, enemies on the field and off obstacles."""
    arena = make_arena(arena_params)
    enemy_size = (float(arena_params.enemy_size[0]), float(arena_params.enemy_size[1]))
    robot_size = (float(arena_params.robot_size[0]), float(arena_params.robot_size[1]))
    check_case_in_arena(case, arena, enemy_size)
    grid = Grid(arena, arena_params.cell_size, robot_size, tuple(case.enemy_boxes(enemy_size)))
    start_cell = grid.cell_of(*case.start)
    if not grid.is_free(start_cell):
        raise ArenaError(
            f"case.start = {list(case.start)} falls in cell {start_cell}, which is blocked for a "
            f"{robot_size[0]} x {robot_size[1]} m robot at arena.cell_size = {arena_params.cell_size} m"
        )
    return World(arena, case, grid, robot_size, enemy_size)


def world_params(arena: str | Mapping[str, Any] | ArenaParams, case: str | Mapping[str, Any] | Case):
    """Resolve preset names or mappings into (ArenaParams, Case)."""
    from sim2real.config.presets import build_params, preset

    arena_values = preset("arena", arena) if isinstance(arena, str) else arena
    case_values = preset("case", case) if isinstance(case, str) else case
    return build_params(ArenaParams, arena_values, "arena"), build_params(Case, case_values, "case")
