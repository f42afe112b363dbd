"""The decision grid's explicit origin and alignment, the real RoboRTS map as an arena, and as a twin's gap."""

import json

import numpy as np
import pandas as pd
import pytest
from support.maps import SHARED_MAP, needs_map

from sim2real.core.errors import ConfigError
from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_arena_env
from sim2real.robots.sim import SimParams
from sim2real.world.arena import ArenaError, arena_from_spec
from sim2real.world.build import ArenaParams
from sim2real.world.grid import Grid


def rosmap(**extra) -> dict:
    return {**preset("arena", "rosmap"), "map_yaml": str(SHARED_MAP), **extra}


def test_grid_origin_shape_alignment_and_slack():
    field = arena_from_spec("short", [7.95, 4.95], {})
    assert Grid(field, 1.0, (0.6, 0.45)).shape == (4, 7)  # whole cells that fit, centred
    assert Grid(field, 1.0, (0.6, 0.45), slack=0.1, align="lower_left").centre((4, 7)) == (7.5, 4.5)
    assert Grid(field, 1.0, (0.6, 0.45), slack=0.04).shape == (4, 7)  # 5 cm short is more than 4 % of a cell
    assert Grid(field, 1.0, (0.6, 0.45)).centre((0, 0)) == pytest.approx((0.975, 0.975))
    assert Grid(field, 1.0, (0.6, 0.45), align="lower_left").centre((0, 0)) == (0.5, 0.5)
    fixed = Grid(field, 1.0, (0.6, 0.45), origin=(0.0, 0.0), cells=(5, 8))
    assert fixed.shape == (5, 8) and fixed.centre((4, 7)) == (7.5, 4.5) and fixed.cell_of(7.9, 4.9) == (4, 7)
    assert fixed.is_free((4, 7))  # the robot's 0.60 x 0.45 m footprint at (7.5, 4.5) still fits in 7.95 x 4.95 m
    assert "8 x 5 grid (cols x rows) of 1 m cells" in fixed.describe()
    with pytest.raises(ArenaError, match=r"arena\.grid_align = 'middle'"):
        Grid(field, 1.0, (0.6, 0.45), align="middle")


@pytest.mark.parametrize(
    ("values", "key"),
    [
        ({"grid_shape": [5]}, "arena.grid_shape"),
        ({"grid_shape": [0, 8]}, "arena.grid_shape"),
        ({"grid_origin": [0.0, float("nan")]}, "arena.grid_origin"),
        ({"map_offset": [float("inf"), 0.0]}, "arena.map_offset"),
        ({"grid_align": "middle"}, "arena.grid_align"),
        ({"grid_slack": 1.0}, "arena.grid_slack"),
        ({"grid_slack": float("nan")}, "arena.grid_slack"),
        ({"cell_size": float("nan")}, "arena.cell_size"),
    ],
)
def test_bad_grid_settings_name_the_key(values, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        build_params(ArenaParams, {**preset("arena", "icra2019"), **values}, "arena")


@needs_map
@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_the_real_map_gives_the_nominal_8_by_5_grid_and_the_cases_work(case):
    nominal = build_arena_env(case=case)
    real = build_arena_env(case=case, arena=rosmap())
    grid, expected = real.world.grid, nominal.world.grid
    assert grid.shape == expected.shape == (5, 8)
    assert all(grid.centre(c) == expected.centre(c) for c in np.ndindex(*grid.shape))
    assert real.world.arena.bounds.x_max == pytest.approx(7.95) and real.world.arena.bounds.y_min == 0.0
    # the map's obstacles are one pixel (5 cm) thicker than the table's on their lower side: O6 then reaches
    # y = 3.70 and the 0.45 m robot at (1.5, 3.5) no longer clears it (2.5 cm of room in the nominal arena)
    differ = [tuple(int(v) for v in c) for c in np.argwhere(grid.free != expected.free)]
    assert differ == [(3, 1)]
    assert real.oracle.reward == nominal.oracle.reward == 8.0
    obs, _ = real.reset(seed=0)
    assert obs[0] == pytest.approx(0.5, abs=0.1)


@needs_map
def test_the_real_map_without_the_explicit_grid_reports_the_grid_it_got():
    values = rosmap(grid_align="centre", grid_slack=0.0, map_offset=[0.0, 0.0])  # whole cells, centred, map frame
    with pytest.raises(ArenaError) as error:
        build_arena_env(case="1v2", arena=values)
    message = str(error.value)
    assert "case.start = [0.5, 0.5] falls in cell (-1, -1), which lies outside the 7 x 4 grid" in message
    assert "field x 0.100..8.050, y 0.100..5.050 m" in message and "arena.grid_origin" in message


@needs_map
def test_the_real_map_as_the_twins_gap():
    backend = {**preset("backend", "twin"), "gap": {**preset("gap", "none"), "name": "rosmap",
                                                     "map_yaml": str(SHARED_MAP)}}  # fmt: skip
    env = build_arena_env(case="1v2", backend=backend)
    field = env.backend.field
    assert [o.name for o in env.world.arena.obstacles] == [f"O{i}" for i in range(1, 8)]  # the detector's map
    assert (field.bounds.x_min, field.bounds.x_max) == pytest.approx((0.0, 7.95))
    assert len(field.obstacles) == 13  # the map's pieces, in the field frame
    assert field.record()["cells_blocked_on_field"] == [[3, 1]]
    assert env.oracle.reward == 8.0
    env.reset(seed=0)
    total = sum(env.step(a)[1] for a in env.oracle.actions)
    assert total >= 5  # the nominal optimal path still mostly works on the real map
    params = build_params(SimParams, backend, "backend")
    assert params.gap.active and params.gap.map_offset is None  # the map's inner wall corner: 0.10 m here
    shifted = {**backend, "gap": {**backend["gap"], "map_offset": [0.0, 0.0]}}  # left in the map frame
    assert build_arena_env(case="1v2", backend=shifted).backend.field.bounds.x_min == pytest.approx(0.10)


@needs_map
def test_the_real_map_through_sim2real_train_in_both_cases_sim_and_twin_with_and_without_a_gap(train_cli, tmp_path):
    """What a user runs: arena=rosmap arena.map_yaml=<the RoboRTS map> through the CLI. Its gap used to crash in
    set-up (the gap's navigation grid lost the map's grid slack: 4 x 7 cells against the nominal 5 x 8)."""
    sweep = tmp_path / "sweep"
    args = ["-m", "arena=rosmap", f"arena.map_yaml={SHARED_MAP}", "case=1v1,1v2", "backend=sim,twin",
            "gap=none,mild", "algo=random", "train.episodes=1", "eval.episodes=1", "output.progress=false",
            f"hydra.sweep.dir={sweep}"]  # fmt: skip
    assert train_cli(args) == 0
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir() and (p / "episodes.csv").is_file())
    assert len(jobs) == 8
    for job in jobs:
        assert pd.read_csv(job / "episodes.csv")["phase"].tolist() == ["train", "test"]
        field = json.loads((job / "field.json").read_text())
        assert field["gap"] in ("none", "mild") and field["optimal_reward"] > 0
        blocked = field["field"]["cells_blocked_on_field"]  # cells of the nominal 8 x 5 grid
        assert all(0 <= row < 5 and 0 <= col < 8 for row, col in blocked)
