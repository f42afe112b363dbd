"""The tianshou DQN agent behind the Agent protocol: learning, greedy tests, exact state round trips."""

import copy
import dataclasses

import numpy as np
import pytest
import torch
from tianshou.algorithm import DQN

from sim2real.agents.dqn import DQNAgent, make_agent, warm_up
from sim2real.agents.dqn_params import DQNParams
from sim2real.experiment.factory import build_arena_env
from sim2real.experiment.runner.episode import run_episode
from sim2real.experiment.runner.seeding import seed_everything

SMALL = DQNParams(hidden_sizes=[16, 16], buffer_size=200, batch_size=8)


@pytest.fixture(scope="module")
def env():
    return build_arena_env(case="1v2", backend="sim")


def q_values(agent: DQNAgent, obs_BO: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return agent.policy.model(torch.as_tensor(obs_BO))[0].numpy()


def test_it_is_tianshou_dqn_with_the_papers_settings(env):
    agent = DQNAgent(DQNParams(), env.observation_space, env.action_space, seed=0)
    assert isinstance(agent.algorithm, DQN)
    assert agent.algorithm.gamma == 0.9 and not agent.algorithm.is_double
    assert agent.policy.eps_training == 0.1 and agent.policy.eps_inference == 0.0
    linear = [m for m in agent.policy.model.modules() if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linear] == [128, 128, 4]
    assert any(isinstance(m, torch.nn.ReLU) for m in agent.policy.model.modules())
    assert agent.buffer.maxsize == 20000


def test_one_gradient_update_per_step(env):
    seed_everything(0)
    agent = make_agent(SMALL, env, seed=0)
    run_episode(env, agent, learn=True, seed=0)
    assert agent.n_updates == 10 and len(agent.buffer) == 10
    diagnostics = run_episode(env, agent, learn=True).diagnostics
    assert agent.n_updates == 20 and np.isfinite(diagnostics["loss"])
    run_episode(env, agent, learn=False)  # test episodes neither store nor learn
    assert agent.n_updates == 20 and len(agent.buffer) == 20


def test_greedy_actions_follow_the_q_network(env):
    seed_everything(1)
    agent = make_agent(dataclasses.replace(SMALL, eps_train=1.0), env, seed=1)
    obs_BO = np.random.default_rng(0).uniform(0, 5, size=(20, 9)).astype(np.float32)
    greedy = [agent.act(obs, explore=False) for obs in obs_BO]
    assert greedy == list(q_values(agent, obs_BO).argmax(axis=1))
    explored = [agent.act(obs, explore=True) for obs in obs_BO]  # eps 1: uniform, not the argmax
    assert explored != greedy


def test_learning_moves_the_q_values_towards_the_rewards(env):
    seed_everything(2)
    agent = make_agent(dataclasses.replace(SMALL, lr=0.01, gamma=0.0), env, seed=2)
    obs = np.zeros(9, dtype=np.float32)
    before = q_values(agent, obs[None])[0, 1]
    for _ in range(60):
        agent.observe(obs, 1, 1.0, obs, False, False)
    assert abs(q_values(agent, obs[None])[0, 1] - 1.0) < abs(before - 1.0) / 2


def test_state_dict_round_trip_continues_exactly(env):
    seed_everything(3)
    agent = make_agent(SMALL, env, seed=3)
    for _ in range(3):
        run_episode(env, agent, learn=True, seed=3)
    state = copy.deepcopy(agent.state_dict())
    rng = np.random.get_state(), torch.get_rng_state()
    run_episode(env, agent, learn=True, seed=4)
    expected = q_values(agent, agent.buffer.obs[:20])

    seed_everything(99)
    clone = make_agent(SMALL, env, seed=99)
    clone.load_state_dict(state)
    np.random.set_state(rng[0])
    torch.set_rng_state(rng[1])
    assert len(clone.buffer) == 30 and clone.n_updates == 30
    run_episode(env, clone, learn=True, seed=4)
    np.testing.assert_array_equal(q_values(clone, agent.buffer.obs[:20]), expected)


def test_warm_up_leaves_every_generator_untouched(env):
    seed_everything(5)
    before = np.random.get_state()[1].copy(), torch.get_rng_state().clone()
    warm_up(SMALL, env)
    assert (np.random.get_state()[1] == before[0]).all()
    assert torch.equal(torch.get_rng_state(), before[1])


@pytest.mark.parametrize(
    ("key", "value"), [("lr", -1e-3), ("eps_train", 1.2), ("gamma", -0.1), ("batch_size", 0), ("hidden_sizes", [])]
)
def test_params_reject_out_of_range_values(key, value):
    with pytest.raises(ValueError, match=f"algo.{key}"):
        DQNParams(**{key: value})
