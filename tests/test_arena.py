import numpy as np
import pytest

from sim2real.experiment.config.presets import preset
from sim2real.world.arena import ArenaError, arena_from_spec
from sim2real.world.build import ArenaParams, make_arena
from sim2real.world.grid import Grid


@pytest.fixture(scope="module")
def icra():
    return make_arena(ArenaParams(**preset("arena", "icra2019")))


def test_icra2019_has_the_seven_obstacles_and_zones(icra):
    assert icra.width == 8.0 and icra.height == 5.0
    assert [o.name for o in icra.obstacles] == [f"O{i}" for i in range(1, 8)]
    o4 = icra.obstacles[3]
    assert (o4.x_min, o4.y_min, o4.x_max, o4.y_max) == (3.5, 2.375, 4.5, 2.625)
    assert icra.zone("red_supply").centre == (4.0, 4.5)
    # the layout is point-symmetric about the field centre (4.0, 2.5)
    for a, b in [(0, 6), (1, 5), (2, 4)]:
        p, q = icra.obstacles[a], icra.obstacles[b]
        assert np.allclose([p.x_min + q.x_max, p.y_min + q.y_max], [8.0, 5.0])
    with pytest.raises(ArenaError, match="no zone"):
        icra.zone("moat")


def test_arena_is_immutable(icra):
    with pytest.raises(AttributeError):
        icra.name = "other"  # type: ignore[misc]


def test_in_obstacle_is_vectorised_with_margin(icra):
    inside = icra.in_obstacle(np.array([3.3, 3.2, 3.2, 0.5]), np.array([0.5, 0.5, 0.5, 0.5]), margin=0.0)
    assert inside.tolist() == [True, False, False, False]
    assert icra.in_obstacle(3.2, 0.5, margin=0.06)  # O1 starts at x = 3.25


def test_grid_cells_hand_computed(icra):
    grid = Grid(icra, 1.0, (0.60, 0.45))
    assert grid.shape == (5, 8)
    assert grid.centre((0, 0)) == (0.5, 0.5) and grid.centre((4, 7)) == (7.5, 4.5)
    assert grid.cell_of(3.99, 2.01) == (2, 3)
    # footprint at (3.5, 0.5) spans x 3.2..3.8 and hits O1 (x 3.25..3.5); at (2.5, 0.5) it is clear
    assert not grid.is_free((0, 3)) and grid.is_free((0, 2))
    # O4 (x 3.5..4.5, y 2.375..2.625) blocks both centre cells of row 2
    assert not grid.is_free((2, 3)) and not grid.is_free((2, 4))
    assert grid.next_cell((0, 0), 3) == (0, 0)  # south of the bottom row: stays
    assert grid.next_cell((0, 0), 0) == (0, 1)
    assert grid.next_cell((0, 2), 0) == (0, 2)  # east into O1: stays
    assert grid.shortest_path((0, 0), (0, 2)) == [(0, 0), (0, 1), (0, 2)]
    assert grid.shortest_path((0, 0), (0, 3)) is None


def test_grid_half_metre_cells(icra):
    grid = Grid(icra, 0.5, (0.60, 0.45))
    assert grid.shape == (10, 16)
    assert grid.centre((0, 0)) == (0.25, 0.25)
    # a 0.6 m robot does not fit in a corner cell of 0.5 m: its footprint leaves the field
    assert not grid.is_free((0, 0)) and grid.is_free((1, 1))


def test_cell_size_leaving_no_free_cell_is_named(icra):
    narrow = arena_from_spec("narrow", [2.0, 0.4], {})
    with pytest.raises(ArenaError, match=r"arena.cell_size = 0.4 m leaves no free cell"):
        Grid(narrow, 0.4, (0.60, 0.45))  # the field is 0.40 m wide, the robot 0.45 m
    with pytest.raises(ArenaError, match="larger than"):
        Grid(icra, 9.0, (0.60, 0.45))


def test_a_grid_too_fine_to_build_is_refused_before_it_is_built(icra):
    """arena.cell_size = 0.001 hung in set-up (40 million cells); the bound names the smallest cell size."""
    with pytest.raises(ArenaError, match=r"at most 100,000 are supported \(arena.cell_size >= 0.02 m here\)"):
        Grid(icra, 0.001, (0.60, 0.45))
    assert Grid(icra, 0.05, (0.60, 0.45)).shape == (100, 160)


def test_obstacle_outside_field_is_named():
    with pytest.raises(ArenaError, match=r"arena.obstacles.far"):
        arena_from_spec("x", [2.0, 2.0], {"far": [5.0, 5.0, 6.0, 6.0]})
    with pytest.raises(ArenaError, match=r"arena.obstacles.short"):
        arena_from_spec("x", [2.0, 2.0], {"short": [0.0, 0.0, 1.0]})
