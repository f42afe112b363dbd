"""The decision grid over the field: cells, free and blocked cells, 4-neighbour moves, shortest paths.

A cell is addressed as (row, col): row counts up along y, col along x, from the grid's lower-left corner.
By default the grid holds as many whole cells as fit in the field and is centred in it (``align="centre"``) or
starts at the field's lower-left corner (``align="lower_left"``); ``origin`` (the map-frame corner of cell (0, 0))
and ``cells`` (rows, cols) fix it explicitly, e.g. to keep the nominal 8 x 5 grid on a ROS map that decodes a
few centimetres short. A cell is blocked when the robot's footprint (length along x, yaw 0) centred on it leaves
the field or overlaps a known obstacle or an extra box (an enemy).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property

import numpy as np

from sim2real.core.checks import one_of, positive, within
from sim2real.world.arena import Arena, ArenaError
from sim2real.world.geometry import box_corners, convex_polygons_overlap

Cell = tuple[int, int]

#: Action index -> (d_row, d_col): 0 east (+x), 1 north (+y), 2 west (-x), 3 south (-y).
MOVES: tuple[Cell, ...] = ((0, 1), (1, 0), (0, -1), (-1, 0))
MOVE_NAMES: tuple[str, ...] = ("east", "north", "west", "south")
#: Most cells a grid may have: the set-up (free cells, the oracle's visibility map) grows with every cell.
MAX_CELLS = 100_000


class GridAlign(StrEnum):
    """``arena.grid_align``: where a grid without an explicit origin sits in the field."""

    centre = "centre"
    lower_left = "lower_left"


@dataclass(frozen=True)
class Grid:
    """Cells of ``cell_size`` metres over ``arena``, blocked for a ``footprint`` (length x width, metres) robot.

    ``extra_boxes`` are corner arrays (4, 2) of further obstacles, for example the enemy robots of a case.
    ``origin`` (map frame, metres) and ``cells`` (n_rows, n_cols) fix the grid's placement and size; None derives
    them from the field (whole cells that fit, placed by ``align``: a :class:`GridAlign`). ``slack``: a field
    up to this fraction of a cell short of another whole cell still gets it (a map a pixel or two short).
    """

    arena: Arena
    cell_size: float
    footprint: tuple[float, float]
    extra_boxes: tuple[np.ndarray, ...] = ()
    origin: tuple[float, float] | None = None
    cells: tuple[int, int] | None = None
    align: GridAlign = GridAlign.centre
    slack: float = 0.0

    def __post_init__(self) -> None:
        positive("arena.cell_size", self.cell_size, error=ArenaError)
        one_of("arena.grid_align", self.align, GridAlign, error=ArenaError)
        within("arena.grid_slack", self.slack, 0.0, 1.0, open_high=True, error=ArenaError)
        if self.n_rows < 1 or self.n_cols < 1:
            raise ArenaError(
                f"arena.cell_size = {self.cell_size} m is larger than the {self.arena.width:g} x "
                f"{self.arena.height:g} m field"
            )
        if self.n_rows * self.n_cols > MAX_CELLS:
            smallest = float(np.sqrt(self.arena.width * self.arena.height / MAX_CELLS))
            raise ArenaError(
                f"arena.cell_size = {self.cell_size} m gives {self.n_rows} x {self.n_cols} = "
                f"{self.n_rows * self.n_cols:,} cells on the {self.arena.width:.6g} x {self.arena.height:.6g} m "
                f"field; at most {MAX_CELLS:,} are supported (arena.cell_size >= {smallest:.3g} m here)"
            )
        if not self.free.any():
            raise ArenaError(
                f"arena.cell_size = {self.cell_size} m leaves no free cell for a "
                f"{self.footprint[0]} x {self.footprint[1]} m robot in {self.describe()}"
            )

    @cached_property
    def n_cols(self) -> int:
        if self.cells is not None:
            return int(self.cells[1])
        return int(np.floor(self.arena.width / self.cell_size + self.slack + 1e-9))

    @cached_property
    def n_rows(self) -> int:
        if self.cells is not None:
            return int(self.cells[0])
        return int(np.floor(self.arena.height / self.cell_size + self.slack + 1e-9))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n_rows, self.n_cols)

    @cached_property
    def _offset(self) -> tuple[float, float]:
        """Map-frame corner (x, y) of cell (0, 0), metres."""
        if self.origin is not None:
            return (float(self.origin[0]), float(self.origin[1]))
        b = self.arena.bounds
        if self.align == "lower_left":
            return (b.x_min, b.y_min)
        return (
            b.x_min + 0.5 * (self.arena.width - self.n_cols * self.cell_size),
            b.y_min + 0.5 * (self.arena.height - self.n_rows * self.cell_size),
        )

    def describe(self) -> str:
        """The grid as a user sees it in an error message: size, cells, origin and the field it covers."""
        ox, oy = self._offset
        b = self.arena.bounds
        return (
            f"the {self.n_cols} x {self.n_rows} grid (cols x rows) of {self.cell_size:g} m cells with cell (0, 0)'s "
            f"lower-left corner at ({ox:.3f}, {oy:.3f}) on the field x {b.x_min:.3f}..{b.x_max:.3f}, "
            f"y {b.y_min:.3f}..{b.y_max:.3f} m"
        )

    def centre(self, cell: Cell) -> tuple[float, float]:
        """Map-frame centre (x, y) of a cell, metres."""
        ox, oy = self._offset
        return (ox + (cell[1] + 0.5) * self.cell_size, oy + (cell[0] + 0.5) * self.cell_size)

    def cell_of(self, x: float, y: float) -> Cell:
        """The cell containing map-frame point (x, y) (may lie outside the grid)."""
        ox, oy = self._offset
        return (math.floor((y - oy) / self.cell_size), math.floor((x - ox) / self.cell_size))

    def in_grid(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.n_rows and 0 <= cell[1] < self.n_cols

    @cached_property
    def free(self) -> np.ndarray:
        """Boolean (n_rows, n_cols): True where the robot fits."""
        rows, cols = np.meshgrid(np.arange(self.n_rows), np.arange(self.n_cols), indexing="ij")
        ox, oy = self._offset
        cx = ox + (cols + 0.5) * self.cell_size
        cy = oy + (rows + 0.5) * self.cell_size
        hx, hy = 0.5 * self.footprint[0], 0.5 * self.footprint[1]
        b = self.arena.bounds
        free = (cx - hx >= b.x_min - 1e-9) & (cx + hx <= b.x_max + 1e-9)
        free &= (cy - hy >= b.y_min - 1e-9) & (cy + hy <= b.y_max + 1e-9)
        for r in self.arena.obstacles:
            free &= ~((cx - hx < r.x_max) & (r.x_min < cx + hx) & (cy - hy < r.y_max) & (r.y_min < cy + hy))
        for box in self.extra_boxes:
            for row, col in zip(*np.nonzero(free), strict=True):
                robot = box_corners(float(cx[row, col]), float(cy[row, col]), 0.0, *self.footprint)
                if convex_polygons_overlap(robot, box):
                    free[row, col] = False
        free.setflags(write=False)
        return free

    def is_free(self, cell: Cell) -> bool:
        return self.in_grid(cell) and bool(self.free[cell])

    def free_cells(self) -> list[Cell]:
        return [(int(r), int(c)) for r, c in zip(*np.nonzero(self.free), strict=True)]

    @staticmethod
    def neighbour(cell: Cell, action: int) -> Cell:
        """The cell one move ``action`` (index into :data:`MOVES`) away; it may be blocked or off the grid."""
        d_row, d_col = MOVES[action]
        return (cell[0] + d_row, cell[1] + d_col)

    def next_cell(self, cell: Cell, action: int) -> Cell:
        """Where ``action`` takes the robot: the neighbour if free, else it stays."""
        target = self.neighbour(cell, action)
        return target if self.is_free(target) else cell

    def shortest_path(self, start: Cell, goal: Cell) -> list[Cell] | None:
        """Breadth-first 4-neighbour path from start to goal over free cells (both included), None if none."""
        if not (self.is_free(start) and self.is_free(goal)):
            return None
        parent: dict[Cell, Cell | None] = {start: None}
        queue = deque([start])
        while queue:
            cell = queue.popleft()
            if cell == goal:
                path = [cell]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])  # type: ignore[arg-type]
                return path[::-1]
            for action in range(len(MOVES)):
                nxt = self.neighbour(cell, action)
                if nxt not in parent and self.is_free(nxt):
                    parent[nxt] = cell
                    queue.append(nxt)
        return None

    def reachable(self, start: Cell) -> set[Cell]:
        """Every free cell connected to ``start``."""
        seen = {start} if self.is_free(start) else set()
        queue = deque(seen)
        while queue:
            cell = queue.popleft()
            for action in range(len(MOVES)):
                nxt = self.neighbour(cell, action)
                if nxt not in seen and self.is_free(nxt):
                    seen.add(nxt)
                    queue.append(nxt)
        return seen
