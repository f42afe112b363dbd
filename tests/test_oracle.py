import numpy as np
import pytest

from sim2real.envs.oracle import optimal_episode, solve_case, visibility_map
from sim2real.experiment.factory import build_arena_env
from sim2real.world.arena import arena_from_spec
from sim2real.world.grid import Grid


def test_dp_on_a_small_hand_made_grid():
    """A 1 x 4 corridor; reward only in the far cell, 3 moves away; 5 moves per episode."""
    arena = arena_from_spec("corridor", [4.0, 1.0], {})
    grid = Grid(arena, 1.0, (0.6, 0.45))
    reward = np.array([[0.0, 0.0, 0.0, 1.0]])
    result = optimal_episode(grid, reward, (0, 0), horizon=5)
    # three moves east, then two more "east" moves into the wall hold the cell: 1 + 1 + 1
    assert result.reward == 3.0
    assert result.actions[:3] == (0, 0, 0)
    assert result.path[-1] == (0, 3)


def test_dp_in_open_space_must_leave_and_come_back():
    """3 x 5 cells, reward only in the centre cell (1, 2), whose four neighbours are all free."""
    arena = arena_from_spec("open", [5.0, 3.0], {})
    grid = Grid(arena, 1.0, (0.6, 0.45))
    reward = np.zeros((3, 5))
    reward[1, 2] = 1.0
    result = optimal_episode(grid, reward, (0, 0), horizon=5)
    # 3 moves to get there (+1), one away (0), one back (+1)
    assert result.reward == 2.0
    assert result.path[3] == (1, 2) and result.path[5] == (1, 2) and result.path[4] != (1, 2)


def test_oracle_of_a_small_arena_with_an_enemy():
    env = build_arena_env(
        arena={"name": "small", "size": [3.0, 2.0], "cell_size": 1.0, "obstacles": {"wall": [1.45, 0.0, 1.55, 1.0]}},
        case={"name": "s", "start": [0.5, 0.5], "enemies": [[2.5, 0.5, 90.0]], "target": 1, "episode_length": 4},
    )
    visible = visibility_map(env.world, env.lidar)
    assert visible[0, 0] == 0  # hidden behind the wall
    assert visible[1, 0] == 1 and visible[1, 1] == 1
    result = solve_case(env.world, env.lidar)
    assert result.reward == 4.0  # first move north already sees it, then hold against the top wall
    assert result.actions[0] == 1


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_oracle_matches_an_executed_episode(case):
    env = build_arena_env(case=case)
    result = solve_case(env.world, env.lidar)
    env.reset(seed=0)
    total = sum(env.step(a)[1] for a in result.actions)
    assert total == result.reward
