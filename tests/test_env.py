import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim2real
from sim2real.experiment.factory import build_arena_env


@pytest.mark.parametrize("backend", ["sim", "twin"])
@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_gymnasium_check_env(case, backend):
    env = gym.make(sim2real.ENV_ID, case=case, backend=backend)
    check_env(env.unwrapped, skip_render_check=True)


def _rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    trace = [obs.copy()]
    for action in actions:
        obs, reward, _, _, info = env.step(action)
        trace.append(np.concatenate([obs, [reward, info["exec_s"], info["true_x"], float(info["reached"])]]))
    return trace


@pytest.mark.parametrize("backend", ["sim", "twin"])
def test_deterministic_under_reset_seed(backend):
    actions = [0, 0, 1, 1, 0, 3, 2, 1, 0, 0]
    a = _rollout(build_arena_env(case="1v2", backend=backend), 7, actions)
    b = _rollout(build_arena_env(case="1v2", backend=backend), 7, actions)
    c = _rollout(build_arena_env(case="1v2", backend=backend), 8, actions)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_episode_reward_timing_and_info():
    env = build_arena_env(case="1v1", backend="sim")
    obs, info = env.reset(seed=0)
    assert obs.shape == (9,) and obs.dtype == np.float32
    assert info["cell"] == (0, 0) and info["robot_s"] == 0.0
    total, truncated, steps = 0.0, False, 0
    for action in [0, 0, 1, 0, 3, 3, 3, 3, 3, 3]:  # the oracle's path, then hold by pushing into the wall
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        assert not terminated
        total += reward
    assert truncated and steps == 10
    assert total == 8.0
    # a one-cell move takes 2 s planning + 1 m / 0.25 m/s + 4 s settling on the robot clock; Gazebo runs 2.4x
    assert info["robot_s"] == pytest.approx(6.0)  # the last move was into the wall: no travel
    assert info["exec_s"] == pytest.approx(6.0 / 2.4)
    assert (not info["reached"] and "blocked" in info["message"]) or "outside" in info["message"]


def test_blocked_goal_leaves_the_robot_in_place():
    env = build_arena_env(case="1v1")
    env.reset(seed=0)
    env.step(0)
    env.step(0)  # now at (0, 2), next to O1
    _, _, _, _, info = env.step(0)
    assert info["cell"] == (0, 2) and not info["reached"] and "blocked" in info["message"]
    assert info["true_x"] == pytest.approx(2.5, abs=0.05)


def test_twin_has_navigation_failures_and_sim_has_none():
    def failures(backend):
        env = build_arena_env(case="1v1", backend=backend)
        env.reset(seed=3)
        count = 0
        for t in range(300):
            if t % 10 == 0:
                env.reset()
            _, _, _, _, info = env.step([1, 3][t % 2])  # north/south between free cells
            count += "navigation failed" in info["message"]
        return count

    assert failures("sim") == 0
    assert 3 <= failures("twin") <= 30  # 5 % of 300


def test_invalid_action_is_rejected():
    env = build_arena_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(4)


def test_every_move_names_its_outcome_and_a_refused_move_costs_refused_move_s():
    from sim2real.experiment.config.presets import preset

    env = build_arena_env(case="1v1", backend="sim")
    env.reset(seed=0)
    outcomes = [env.step(a)[4]["outcome"] for a in (3, 2, 0, 0, 0)]  # south, west: off the field; east x3
    assert outcomes == ["off_field", "off_field", "reached", "reached", "blocked"]  # the third east hits O1
    _, _, _, _, info = env.step(0)
    assert info["robot_s"] == pytest.approx(6.0)  # null: planning_s + settle_s, the time model's default
    cheap = build_arena_env(case="1v1", backend={**preset("backend", "sim"), "refused_move_s": 0.1})
    cheap.reset(seed=0)
    _, _, _, _, info = cheap.step(3)
    assert (info["outcome"], info["robot_s"]) == ("off_field", pytest.approx(0.1))  # what backend=ros measures


def test_navigation_failures_are_outcome_nav_failed():
    env = build_arena_env(case="1v1", backend="twin")
    env.reset(seed=3)
    seen = set()
    for t in range(300):
        if t % 10 == 0:
            env.reset()
        _, _, _, _, info = env.step([1, 3][t % 2])
        seen.add((info["outcome"], info["reached"]))
    assert ("nav_failed", False) in seen  # after one, the next south move may leave the field
    assert seen <= {("reached", True), ("nav_failed", False), ("off_field", False)}
