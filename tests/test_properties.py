"""Property-based tests (hypothesis) of the pure parts: geometry, ray casting against boxes, the grid, detection on
synthetic scans, the map_server loader and writer, and config validation (every non-finite or out-of-range number
is refused naming its key). Few examples each and no deadline: the cores are shared. The examples are the same on
every run (the derandomised profile of ``conftest.py``); ``SIM2REAL_HYPOTHESIS=explore`` draws new ones, ten times as
many."""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from sim2real.agents.dqn_params import DQNParams
from sim2real.agents.registry import params_class
from sim2real.core.errors import ConfigError
from sim2real.core.types import Pose2D
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.config.schema import EvalSection, OutputSection, TrainSection
from sim2real.robots.ros.params import RosParams
from sim2real.robots.sim import SimParams
from sim2real.sensing.detection import DetectionParams, detect_enemies
from sim2real.sensing.lidar import LidarSpec, cast_rays, simulate_scan
from sim2real.sensing.visibility import world_scene
from sim2real.world.arena import ArenaError, arena_from_spec
from sim2real.world.build import ArenaParams
from sim2real.world.case import Case
from sim2real.world.geometry import Boxes, Rect, box_corners, convex_polygons_overlap, points_in_convex_polygon
from sim2real.world.grid import MOVES, Grid
from sim2real.world.rosmap import load_ros_map, write_ros_map

#: a numpy warning (overflow, invalid value) is a failure here: it used to hide behind a passing test
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

_SCALE = 10 if not settings.default.derandomize else 1  # exploring: many more examples
FEW = settings(max_examples=25 * _SCALE)
SOME = settings(max_examples=60 * _SCALE)


def num(low: float, high: float) -> st.SearchStrategy[float]:
    """Finite floats in [low, high], no subnormals: Deep PILCO's tests turn on flush-to-zero for the process."""
    return st.floats(low, high, allow_nan=False, allow_infinity=False, allow_subnormal=False)


coord = num(-10, 10)
size = num(0.05, 4)
angle = num(-math.pi, math.pi)


@st.composite
def rects(draw, name: str = "r") -> Rect:
    x, y, w, h = draw(coord), draw(coord), draw(size), draw(size)
    return Rect(x, y, x + w, y + h, name)


# ------------------------------------------------------------------------------------- geometry
@SOME
@given(rects(), rects(), num(0, 2))
@example(Rect(0, 1, 1, 2), Rect(0, 1e-12, 1, 1.000000000001), 0.0)  # overlapping by 1e-12 m: touching, for both
def test_rect_overlap_is_symmetric_and_inflating_keeps_what_was_inside(a: Rect, b: Rect, margin: float) -> None:
    assert a.overlaps(b) == b.overlaps(a)
    assert a.overlaps(a)
    grown = a.inflated(margin)
    corners = a.corners()
    assert grown.contains(corners[:, 0], corners[:, 1]).all()
    assert a.overlaps(b) == convex_polygons_overlap(a.corners(), b.corners())  # the two overlap tests agree


@SOME
@given(coord, coord, angle, size, size)
def test_box_corners_have_the_sides_and_centre_asked_for(x: float, y: float, yaw: float, length: float, width: float):
    c = box_corners(x, y, yaw, length, width)
    assert np.allclose(c.mean(axis=0), [x, y])
    sides = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    assert np.allclose(sorted(sides), sorted([length, length, width, width]))
    inside = points_in_convex_polygon(np.array([[x, y]]), c)
    assert inside.tolist() == [True]


@SOME
@given(coord, coord, angle, size, size, angle, num(0.01, 0.99))
def test_points_inside_a_box_are_inside_its_polygon(x, y, yaw, length, width, direction, fraction):
    """A point a fraction of the way from the centre to the border (along any direction) lies inside."""
    c = box_corners(x, y, yaw, length, width)
    local = np.array([math.cos(direction - yaw), math.sin(direction - yaw)])
    reach = min(0.5 * length / max(abs(local[0]), 1e-12), 0.5 * width / max(abs(local[1]), 1e-12))
    point = np.array([x, y]) + fraction * reach * np.array([math.cos(direction), math.sin(direction)])
    assert points_in_convex_polygon(point[None, :], c).tolist() == [True]


# ------------------------------------------------------------------------------------- ray casting
@SOME
@given(coord, coord, angle, size, size, num(-20, 20), num(-20, 20), angle)
@example(1.0, 1.0, 0.0, 1.0, 0.5, 0.0, -5.0, 2.2250738585072014e-308)  # all but axis-parallel: 1/angle near overflow
def test_a_ray_hit_lies_on_the_box_border_and_nothing_before_it_is_inside(bx, by, yaw, length, width, ox, oy, ray):
    boxes = Boxes.from_corners([box_corners(bx, by, yaw, length, width)])
    corners = box_corners(bx, by, yaw, length, width)
    assume(not points_in_convex_polygon(np.array([[ox, oy]]), corners)[0])
    distance, index = cast_rays((ox, oy), np.array([ray]), boxes, max_range=100.0)
    direction = np.array([math.cos(ray), math.sin(ray)])
    ts = np.linspace(0.0, min(distance[0], 60.0), 200)[:-1]
    before = np.array([ox, oy]) + ts[:, None] * direction
    assert not points_in_convex_polygon(before, corners).any()  # no earlier crossing was missed
    if np.isfinite(distance[0]):
        assert index[0] == 0
        hit = np.array([ox, oy]) + distance[0] * direction
        local = np.array([[math.cos(-yaw), -math.sin(-yaw)], [math.sin(-yaw), math.cos(-yaw)]]) @ (hit - [bx, by])
        on_border = np.isclose(abs(local[0]), 0.5 * length, atol=1e-6) or np.isclose(
            abs(local[1]), 0.5 * width, atol=1e-6
        )
        assert on_border and abs(local[0]) <= 0.5 * length + 1e-6 and abs(local[1]) <= 0.5 * width + 1e-6
    else:
        far = np.array([ox, oy]) + np.linspace(0, 100, 2000)[:, None] * direction
        assert not points_in_convex_polygon(far, corners).any()


@FEW
@given(num(0.3, 7.7), num(0.3, 4.7), angle)
def test_rays_from_inside_the_field_stop_at_the_walls(x: float, y: float, yaw: float) -> None:
    arena = arena_from_spec("empty", [8.0, 5.0], {})
    scene, _ = world_scene(arena, [])
    angles = np.linspace(-math.pi, math.pi, 64, endpoint=False) + yaw
    distance, _ = cast_rays((x, y), angles, scene, max_range=20.0)
    hits = np.array([x, y]) + distance[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    on_wall = (
        np.isclose(hits[:, 0], 0) | np.isclose(hits[:, 0], 8) | np.isclose(hits[:, 1], 0) | np.isclose(hits[:, 1], 5)
    )
    assert np.isfinite(distance).all() and on_wall.all()


# ------------------------------------------------------------------------------------- the grid
@FEW
@given(num(0.3, 2.0), num(0.2, 0.9), num(0.2, 0.9))
@example(0.45, 0.5, 0.5)  # the robot's footprint ends at the field's edge, up to rounding
def test_grid_cells_round_trip_and_free_cells_hold_the_robot(cell_size: float, length: float, width: float) -> None:
    arena = arena_from_spec("field", [8.0, 5.0], {"O": [3.0, 2.0, 4.0, 2.5]})
    try:
        grid = Grid(arena, cell_size, (length, width))
    except ArenaError as err:
        assert "no free cell" in str(err) or "larger than" in str(err)
        return
    for row in range(grid.n_rows):
        for col in range(grid.n_cols):
            assert grid.cell_of(*grid.centre((row, col))) == (row, col)
    for cell in grid.free_cells():
        cx, cy = grid.centre(cell)
        low, high = (cx - length / 2, cy - width / 2), (cx + length / 2, cy + width / 2)
        assert min(low) >= -1e-9 and high[0] <= 8 + 1e-9 and high[1] <= 5 + 1e-9  # the grid's rounding allowance
        robot = Rect(cx - length / 2, cy - width / 2, cx + length / 2, cy + width / 2)
        assert not robot.overlaps(arena.obstacles[0])
        for action in range(len(MOVES)):
            moved = grid.next_cell(cell, action)
            assert grid.is_free(moved) and abs(moved[0] - cell[0]) + abs(moved[1] - cell[1]) <= 1


@FEW
@given(st.data())
def test_shortest_paths_are_free_neighbour_steps_and_reachability_is_symmetric(data) -> None:
    arena = arena_from_spec("field", [8.0, 5.0], {"O": [3.25, 0.0, 3.5, 1.0], "P": [1.4, 1.4, 1.65, 2.4]})
    grid = Grid(arena, 1.0, (0.6, 0.45))
    cells = grid.free_cells()
    a, b = data.draw(st.sampled_from(cells)), data.draw(st.sampled_from(cells))
    path = grid.shortest_path(a, b)
    assert (path is not None) == (b in grid.reachable(a)) == (a in grid.reachable(b))
    if path is not None:
        assert path[0] == a and path[-1] == b and all(grid.is_free(c) for c in path)
        assert all(abs(p[0] - q[0]) + abs(p[1] - q[1]) == 1 for p, q in itertools.pairwise(path))
        assert len(path) - 1 >= abs(a[0] - b[0]) + abs(a[1] - b[1])


# ------------------------------------------------------------------------------------- detection
@FEW
@given(num(0.6, 7.4), num(0.6, 4.4), angle)
def test_an_empty_field_shows_no_enemy_from_any_pose(x: float, y: float, yaw: float) -> None:
    """No gap anywhere: the scan is one closed ring, the room itself (it used to give a phantom enemy)."""
    arena = arena_from_spec("empty", [8.0, 5.0], {})
    scene, _ = world_scene(arena, [])
    lidar = LidarSpec()
    scan, _ = simulate_scan(lidar, Pose2D(x, y, yaw), scene, None)
    assert detect_enemies(scan, Pose2D(x, y, yaw), arena, lidar).count == 0


@FEW
@given(num(1.2, 6.8), num(1.2, 3.8), angle, num(1.2, 2.5), angle, angle)
def test_one_enemy_in_an_empty_field_is_found_near_its_centre(x, y, yaw, distance, bearing, enemy_yaw) -> None:
    ex, ey = x + distance * math.cos(bearing), y + distance * math.sin(bearing)
    assume(0.8 < ex < 7.2 and 0.8 < ey < 4.2)
    arena = arena_from_spec("empty", [8.0, 5.0], {})
    scene, _ = world_scene(arena, [box_corners(ex, ey, enemy_yaw, 0.6, 0.45)])
    lidar = LidarSpec()
    scan, _ = simulate_scan(lidar, Pose2D(x, y, yaw), scene, None)
    found = detect_enemies(scan, Pose2D(x, y, yaw), arena, lidar, DetectionParams())
    assert found.count == 1
    assert np.hypot(*(found.positions[0] - [ex, ey])) < 0.35


# ------------------------------------------------------------------------------------- map loader and writer
@st.composite
def grid_arenas(draw):
    """Fields and obstacles on a 0.05 m raster (so a map_server image holds them exactly)."""
    res = 0.05
    cols, rows = draw(st.integers(20, 120)), draw(st.integers(20, 80))
    obstacles = {}
    for i in range(draw(st.integers(0, 4))):
        c0, r0 = draw(st.integers(1, cols - 4)), draw(st.integers(1, rows - 4))
        c1, r1 = draw(st.integers(c0 + 1, min(cols - 1, c0 + 30))), draw(st.integers(r0 + 1, min(rows - 1, r0 + 30)))
        obstacles[f"X{i}"] = [c0 * res, r0 * res, c1 * res, r1 * res]
    return arena_from_spec("field", [cols * res, rows * res], obstacles)


@FEW
@given(grid_arenas())
def test_map_writer_and_loader_round_trip(tmp_path_factory, arena) -> None:
    folder = tmp_path_factory.mktemp("map")
    loaded = load_ros_map(write_ros_map(arena, folder, resolution=0.05))
    assert np.allclose(
        [loaded.bounds.x_min, loaded.bounds.y_min, loaded.bounds.x_max, loaded.bounds.y_max],
        [arena.bounds.x_min, arena.bounds.y_min, arena.bounds.x_max, arena.bounds.y_max],
    )
    xs = np.arange(arena.bounds.x_min + 0.025, arena.bounds.x_max, 0.05)
    ys = np.arange(arena.bounds.y_min + 0.025, arena.bounds.y_max, 0.05)
    gx, gy = np.meshgrid(xs, ys)
    assert (arena.in_obstacle(gx, gy) == loaded.in_obstacle(gx, gy)).all()  # the same cells are blocked


BAD_MAP_VALUES = {  # key -> values map_server would misread (or that make no map)
    "resolution": ["nan", ".inf", "-1", "0", "fine"],
    "origin": ["[nan, 0.0, 0.0]", "[0.0, .inf, 0.0]", "[a, b, c]", "[0.0, 0.0]", "maybe"],
    "negate": ["maybe", "2", "-1", "0.5", "[1]"],
    "occupied_thresh": ["nan", "2", "-0.5", "x"],
    "free_thresh": ["nan", "0.9", "-1"],
}


@FEW
@given(st.sampled_from([(k, v) for k, values in BAD_MAP_VALUES.items() for v in values]))
def test_bad_map_values_are_refused_naming_the_key(tmp_path_factory, key_value: tuple[str, str]) -> None:
    key, value = key_value
    folder = tmp_path_factory.mktemp("bad")
    write_ros_map(arena_from_spec("field", [2.0, 1.0], {}), folder)
    lines = {"resolution": "0.05", "origin": "[-0.1, -0.1, 0.0]", "negate": "0", "occupied_thresh": "0.65",
             "free_thresh": "0.196", key: value}  # fmt: skip
    text = "image: field.pgm\n" + "".join(f"{k}: {v}\n" for k, v in lines.items())
    (folder / "field.yaml").write_text(text)
    with pytest.raises(ArenaError) as refused:
        load_ros_map(folder / "field.yaml")
    assert key in str(refused.value) and str(folder / "field.yaml") in str(refused.value)


# ------------------------------------------------------------------------------------- config validation
PARAMS = {
    "arena": (ArenaParams, preset("arena", "icra2019")),
    "case": (Case, preset("case", "1v2")),
    "detection": (DetectionParams, preset("detection", "default")),
    "backend": (SimParams, preset("backend", "twin")),
    "backend ros": (RosParams, preset("backend", "ros")),
    "algo dqn": (DQNParams, preset("algo", "dqn")),
    "algo pilco": (params_class("pilco"), preset("algo", "pilco")),
    "train": (TrainSection, {"episodes": 3}),
    "eval": (EvalSection, {"episodes": 3}),
    "output": (OutputSection, {"log_every": 3}),
}


def _float_fields(cls: type, values: dict, prefix: str) -> list[tuple[str, ...]]:
    """Paths of every float field of ``cls`` (nested dataclasses too), as tuples of names."""
    hints = typing.get_type_hints(cls)
    paths: list[tuple[str, ...]] = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            paths += [(f.name, *p) for p in _float_fields(hint, values.get(f.name, {}), f"{prefix}.{f.name}")]
        elif hint is float or hint == (float | None):
            paths.append((f.name,))
    return paths


FLOAT_KEYS = [(section, path) for section, (cls, values) in PARAMS.items() for path in _float_fields(cls, values, "")]
INF_ALLOWED = {"detection.max_radius"}  # fields declared with metadata allow_inf


def _with(values: dict, path: tuple[str, ...], value: object) -> dict:
    values = dict(values)
    if len(path) == 1:
        values[path[0]] = value
    else:
        values[path[0]] = _with(values.get(path[0], {}), path[1:], value)
    return values


def test_every_params_class_has_float_fields_to_check() -> None:
    assert len(FLOAT_KEYS) > 60  # the generic check covers every float of every section (PilcoParams included)


def test_every_non_finite_number_is_refused_naming_its_full_key() -> None:
    """Every float field of every params class (all of them, not a sample), with NaN, inf and -inf."""
    for section, path in FLOAT_KEYS:
        cls, values = PARAMS[section]
        name = section.split()[0]
        full_key = ".".join((name, *path))
        for value in (math.nan, math.inf, -math.inf):
            if math.isinf(value) and full_key in INF_ALLOWED:  # declared allow_inf: only its own range applies
                try:
                    build_params(cls, _with(values, path, value), name)
                except ConfigError as err:
                    assert full_key in str(err)
                continue
            with pytest.raises(ConfigError) as refused:
                build_params(cls, _with(values, path, value), name)
            assert f"{full_key} = {value} must be a finite number" in str(refused.value), (full_key, value)


OUT_OF_RANGE = [  # (section, path, strategy of invalid values)
    ("backend", ("real_time_factor",), num(-1e6, 0)),
    ("backend", ("nav_failure_prob",), num(1.0001, 1e6) | num(-1e6, -1e-6)),
    ("backend", ("speed_mps",), num(-1e6, 0)),
    ("backend", ("stop_noise",), num(-1e6, -1e-9)),
    ("backend", ("refused_move_s",), num(-1e6, -1e-9)),
    ("backend", ("lidar", "dropout"), num(1.0, 10) | num(-10, -1e-9)),
    ("backend", ("lidar", "fov_deg"), num(360.0001, 1e4) | num(-1e4, 0)),
    ("backend", ("lidar", "beams"), st.integers(-100, 2)),
    ("detection", ("max_radius",), num(-1e3, -1e-9)),
    ("detection", ("min_points",), st.integers(-10, 1)),
    ("arena", ("cell_size",), num(-1e3, 0)),
    ("algo dqn", ("lr",), num(-1e3, 0) | num(1.0001, 1e300)),
    ("algo pilco", ("model_lr",), num(1.0001, 1e300)),
    ("algo pilco", ("policy_lr",), num(1.0001, 1e300)),
    ("backend ros", ("settle_s",), num(3600.001, 1e300)),
    ("backend ros", ("reconnect_budget_s",), num(3600.001, 1e300)),
    ("algo dqn", ("gamma",), num(1.0001, 1e3) | num(-1e3, -1e-9)),
    ("algo dqn", ("eps_train",), num(1.0001, 1e3) | num(-1e3, -1e-9)),
    ("algo dqn", ("buffer_size",), st.integers(-1000, 0)),
    ("backend ros", ("goal_timeout_s",), num(-1e6, 0)),
    ("backend ros", ("min_valid_ranges",), num(1.0001, 10) | num(-10, -1e-9)),
    ("backend ros", ("port",), st.integers(65536, 10**6) | st.integers(-10, 0)),
    ("case", ("episode_length",), st.integers(-100, 0)),
    ("train", ("episodes",), st.integers(-100, 0)),
]


@SOME
@given(st.data())
def test_any_out_of_range_number_is_refused_naming_its_key(data) -> None:
    section, path, invalid = data.draw(st.sampled_from(OUT_OF_RANGE))
    value = data.draw(invalid)
    cls, values = PARAMS[section]
    name = section.split()[0]
    with pytest.raises((ConfigError, ArenaError)) as refused:
        build_params(cls, _with(values, path, value), name)
    assert ".".join((name, *path)) in str(refused.value)


def test_values_that_may_be_infinite_opt_out_explicitly() -> None:
    """detection.max_radius = inf means "no size limit"; NaN is still refused."""
    assert build_params(DetectionParams, {"max_radius": math.inf}, "detection").max_radius == math.inf
    with pytest.raises(ConfigError, match=r"detection\.max_radius = nan must be a finite number"):
        build_params(DetectionParams, {"max_radius": math.nan}, "detection")
