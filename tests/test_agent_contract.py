"""The Agent protocol, checked for every registered algorithm with a tiny budget: the same seed gives the same
actions, and a state_dict round trip (through torch.save, as a checkpoint does) continues exactly where it was."""

import copy
import dataclasses
import io

import numpy as np
import pytest
import torch

from sim2real.agents.registry import ALGORITHMS, agent_factory, params_class
from sim2real.experiment.factory import build_arena_env
from sim2real.experiment.runner.episode import run_episode
from sim2real.experiment.runner.seeding import capture_rng, restore_rng, seed_everything

#: the smallest settings that still exercise every part of an algorithm's learning in two or three episodes
TINY = {
    "dqn": {"hidden_sizes": [8, 8], "buffer_size": 50, "batch_size": 4},
    "pilco": {
        "random_episodes": 1,
        "model_iterations": 3,
        "policy_iterations": 2,
        "particles": 4,
        "hidden": [8, 8],
        "class_hidden": [8],
        "policy_hidden": [8],
    },
}


def tiny_params(algo: str):
    params = params_class(algo)()
    fields = {f.name for f in dataclasses.fields(params)}
    return dataclasses.replace(params, **{k: v for k, v in TINY.get(algo, {}).items() if k in fields})


def build(algo: str, seed: int):
    env = build_arena_env(case="1v1", backend="twin")
    seed_everything(seed)
    return env, agent_factory(algo)(tiny_params(algo), env, seed)


def rows(env, agent, episodes: int, learn: bool = True, seed: int | None = None) -> list:
    """Every step row, then each episode's reward and the agent's diagnostics (its losses and objectives)."""
    out: list = []
    for i in range(episodes):
        result = run_episode(env, agent, learn=learn, seed=seed if i == 0 else None, on_step=out.append)
        out += [result.reward, {k: v for k, v in result.diagnostics.items() if not k.endswith("_s")}]  # no clocks
    return out


def through_bytes(state: dict) -> dict:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    return torch.load(buffer, weights_only=False)


def test_every_registered_algorithm_is_covered():
    assert set(ALGORITHMS) >= {"random", "dqn", "pilco"}


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_same_seed_same_rows(algo):
    first = rows(*build(algo, seed=5), episodes=3, seed=5)
    second = rows(*build(algo, seed=5), episodes=3, seed=5)
    assert first == second
    assert first != rows(*build(algo, seed=6), episodes=3, seed=6)


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_state_dict_round_trip_continues_exactly(algo):
    env, agent = build(algo, seed=3)
    rows(env, agent, episodes=2, seed=3)
    saved_agent, saved_rng = through_bytes(agent.state_dict()), through_bytes(capture_rng(env))
    expected = rows(env, agent, episodes=2) + rows(env, agent, episodes=1, learn=False)

    env2, agent2 = build(algo, seed=99)  # a fresh process's agent, differently initialised
    agent2.load_state_dict(saved_agent)
    restore_rng(env2, saved_rng)
    assert rows(env2, agent2, episodes=2) + rows(env2, agent2, episodes=1, learn=False) == expected


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_loading_one_state_twice_gives_the_same_continuation(algo):
    env, agent = build(algo, seed=4)
    rows(env, agent, episodes=2, seed=4)
    state, rng = copy.deepcopy(agent.state_dict()), capture_rng(env)  # a snapshot, as a checkpoint is
    continuations = []
    for _ in range(2):  # the same in-memory snapshot, loaded twice: loading must neither change nor alias it
        agent.load_state_dict(state)
        restore_rng(env, rng)
        continuations.append(rows(env, agent, episodes=2))
    assert continuations[0] == continuations[1]


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_actions_are_in_the_action_space(algo):
    env, agent = build(algo, seed=0)
    obs, _ = env.reset(seed=0)
    for explore in (True, False):
        assert env.action_space.contains(np.int64(agent.act(obs, explore=explore)))
