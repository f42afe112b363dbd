"""The eager rollout's fused moment matching: the same particles and gradients as the plain tensor code that the
compiled rollout traces, including where the first jitter fails and the ladder (or its diagonal fallback) is used."""

import pytest
import torch
from support.rollouts import eager_and_compiled
from torch.autograd import gradcheck

from sim2real.agents.pilco.fused import diagonal_resample, moment_match_resample
from sim2real.agents.pilco.rollout import cholesky_factor, jitter_ladder

LADDER = jitter_ladder(1e-6, 5)


def _plain(states, weights, base, z):
    """What the branch-free code computes: weighted mean and covariance, the ladder's factor, mean + L z."""
    mean = weights.unsqueeze(1) @ states
    diff = states - mean
    cov = (diff.transpose(1, 2) * weights.unsqueeze(1)) @ diff + base
    factor, retries, failed = cholesky_factor(cov, LADDER)
    return mean + z @ factor.transpose(1, 2), retries, failed


def _inputs(kind: str):
    """Two policies' weighted next states (P=2, N=12, D=3), float64; ``degenerate``: no covariance can be factored."""
    generator = torch.Generator().manual_seed(0)
    states = torch.randn(2, 12, 3, dtype=torch.float64, generator=generator)
    weights = torch.rand(2, 12, dtype=torch.float64, generator=generator)
    weights = weights / weights.sum(1, keepdim=True)
    noise = torch.rand(3, dtype=torch.float64, generator=generator) * 0.1
    if kind == "degenerate":  # rank 1 and a negative noise variance: every try fails, the diagonal is used
        states[:, :, 1:] = 0.0
        noise = -0.5 * torch.ones(3, dtype=torch.float64)
    z = torch.randn(5, 3, dtype=torch.float64, generator=generator)
    return states.requires_grad_(), weights.requires_grad_(), torch.diag(noise), z


@pytest.mark.parametrize("kind", ["regular", "degenerate"])
def test_fused_moment_matching_is_the_plain_computation(kind):
    states, weights, base, z = _inputs(kind)
    fused, retries, failed = moment_match_resample(states, weights, base, z, LADDER)
    plain, plain_retries, plain_failed = _plain(states, weights, base, z)
    assert torch.allclose(fused, plain, rtol=1e-10, atol=1e-12)
    if kind == "regular":
        assert retries is None and failed is None and not plain_failed.any() and (plain_retries == 0).all()
    else:
        assert retries is not None and failed is not None and failed.all()
        assert torch.equal(retries, plain_retries) and torch.equal(failed, plain_failed)
    upstream = torch.randn_like(plain)
    expected = torch.autograd.grad(plain, (states, weights), upstream)
    got = torch.autograd.grad(fused, (states, weights), upstream)
    for g, e in zip(got, expected, strict=True):
        assert torch.allclose(g, e, rtol=1e-8, atol=1e-10)
    assert gradcheck(lambda s, w: moment_match_resample(s, w, base, z, LADDER)[0], (states, weights))


def test_fused_diagonal_moment_matching_is_the_plain_computation():
    states, weights, base, z = _inputs("regular")
    variance = torch.diagonal(base) + 1e-6
    fused = diagonal_resample(states, weights, variance, z)
    mean = weights.unsqueeze(1) @ states
    plain = mean + z * torch.sqrt(weights.unsqueeze(1) @ (states - mean) ** 2 + variance)
    assert torch.allclose(fused, plain, rtol=1e-10, atol=1e-12)
    upstream = torch.randn_like(plain)
    expected = torch.autograd.grad(plain, (states, weights), upstream)
    got = torch.autograd.grad(fused, (states, weights), upstream)
    for g, e in zip(got, expected, strict=True):
        assert torch.allclose(g, e, rtol=1e-8, atol=1e-10)
    assert gradcheck(lambda s, w: diagonal_resample(s, w / w.sum(1, keepdim=True), variance, z), (states, weights))


@pytest.mark.parametrize(("features", "covariance"), [("mlp", "full"), ("rbf", "full"), ("mlp", "diag")])
def test_eager_and_compiled_rollouts_agree_with_box_actions_and_moment_matching(tmp_path, features, covariance):
    """One policy (a tanh MLP or radial basis functions), a box action, moment matching (full or diagonal): the
    eager path (2-D transition rows, the fused moment matching) and the plain tensor code that torch.compile traces
    (aot_eager) give one J and one gradient."""
    import gymnasium as gym
    import numpy as np

    from sim2real.agents.pilco.agent import PilcoAgent
    from sim2real.agents.pilco.compiled import RolloutRunner
    from sim2real.agents.pilco.params import PilcoParams
    from sim2real.agents.pilco.spec import PilcoSpec
    from sim2real.envs.task_model import TaskModel

    def reward(state, action, next_state, class_probs):
        return torch.exp(-0.5 * (next_state**2).sum(-1)) - 0.01 * action[..., 0] ** 2

    space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    task = PilcoSpec(space, gym.spaces.Box(-1.0, 1.0, (1,), np.float32), TaskModel(reward=reward, episode_length=5))
    params = PilcoParams(
        hidden=[16, 16], policy_hidden=[8], particles=6, horizon=4, random_episodes=1, compile="false",
        model_iterations=5, policy_iterations=2, policy_features=features, policy_bases=5, covariance=covariance,
    )  # fmt: skip
    agent = PilcoAgent(params=params, task=task, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(2):
        obs = rng.normal(size=3).astype(np.float32)
        for _ in range(5):
            action = rng.uniform(-1, 1, 1).astype(np.float32)
            nxt = (0.9 * obs + 0.1 * action[0] + 0.05 * rng.normal(size=3)).astype(np.float32)
            agent.observe(obs, action, 0.0, nxt, False, False)
            obs = nxt
        agent.end_episode()
    problem, noise = agent.rollout_problem(), agent.draw_noise()
    runner = RolloutRunner(mode="true", cache_dir=str(tmp_path), steps_per_episode=0, backend="aot_eager")
    (eager, eager_grad), (compiled, compiled_grad) = eager_and_compiled(problem, agent.policy, noise, runner)
    assert runner.compiled and runner.new_graphs == 1
    assert torch.allclose(eager, compiled, rtol=1e-5, atol=1e-6)
    assert torch.allclose(eager_grad, compiled_grad, rtol=1e-4, atol=1e-6)
    torch._dynamo.reset()
