"""The shipped cases and the checks on user-supplied ones."""

from collections import deque

import numpy as np
import pytest

from sim2real.core.errors import ConfigError
from sim2real.envs.oracle import solve_case, visibility_map
from sim2real.experiment.factory import build_arena_env
from sim2real.world.arena import ArenaError


def _moves_from_start(env):
    grid, start = env.world.grid, env.world.grid.cell_of(*env.world.case.start)
    dist = {start: 0}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        for a in range(4):
            nxt = grid.next_cell(cell, a)
            if nxt not in dist:
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    return dist


@pytest.mark.parametrize(("case", "target", "enemies"), [("1v1", 1, 1), ("1v2", 2, 2)])
def test_shipped_cases(case, target, enemies):
    env = build_arena_env(case=case)
    assert env.target == target and len(env.world.case.enemies) == enemies
    visible = visibility_map(env.world, env.lidar)
    dist = _moves_from_start(env)
    rewarding = [c for c in dist if visible[c] == target]
    assert min(dist[c] for c in rewarding) >= 3  # the optimum is at least 3 moves from the start
    assert solve_case(env.world, env.lidar).reward == 8.0
    if case == "1v2":
        assert np.sum(visible == 1) > 0  # cells that see only one enemy exist


def _case(**overrides):
    base = {"name": "x", "start": [0.5, 0.5], "enemies": [[4.5, 1.0, 90.0]], "target": 1}
    return {**base, **overrides}


@pytest.mark.parametrize(
    ("case", "message"),
    [
        (_case(start=[3.4, 0.5]), r"case.start = \[3.4, 0.5\] lies inside obstacle O1"),
        (_case(start=[9.0, 0.5]), r"case.start = \[9.0, 0.5\] lies outside the field"),
        (_case(enemies=[[4.0, 2.5, 0.0]]), r"case.enemies\[0\] = \[4.0, 2.5, 0.0\]: the enemy overlaps obstacle O4"),
        (_case(enemies=[[7.9, 2.5, 0.0]]), r"case.enemies\[0\] .* leaves the field"),
        (_case(target=2), r"case.target = 2 must lie between 0 and the number of enemies \(1\)"),
        (_case(enemies=[[1.0, 2.0]]), r"case.enemies\[0\] = \[1.0, 2.0\] must be \[x, y, yaw_deg\]"),
        (
            _case(enemies=[[4.5, 1.0, 90.0], [4.6, 1.2, 0.0]], target=2),
            r"case.enemies\[1\] = \[4.6, 1.2, 0.0\]: the enemy overlaps case.enemies\[0\]",
        ),
    ],
)
def test_bad_cases_name_the_field_and_value(case, message):
    with pytest.raises((ArenaError, ConfigError), match=message):
        build_arena_env(case=case)


def test_start_in_a_blocked_cell_is_named():
    with pytest.raises(ArenaError, match=r"case.start = \[3.1, 0.5\] falls in cell \(0, 3\), which is blocked"):
        build_arena_env(case=_case(start=[3.1, 0.5]))


def test_cell_size_that_disconnects_start_from_every_rewarding_cell():
    arena = {"name": "split", "size": [3.0, 1.0], "cell_size": 1.0, "obstacles": {"wall": [1.45, 0.0, 1.55, 1.0]}}
    with pytest.raises(ArenaError, match=r"arena.cell_size = 1.0 m .*no cell reachable from case.start"):
        build_arena_env(arena=arena, case=_case(enemies=[[2.5, 0.5, 90.0]], start=[0.5, 0.5]))


def test_wrong_type_in_a_case_names_the_key():
    with pytest.raises(ConfigError, match=r"case.target"):
        build_arena_env(case=_case(target="many"))


def test_unknown_preset_lists_the_available_ones():
    with pytest.raises(ConfigError, match=r"no case preset '3v3'; available: \['1v1', '1v2'\]"):
        build_arena_env(case="3v3")
