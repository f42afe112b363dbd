"""Deep PILCO's general task API on small synthetic tasks: reward with action, termination, start distributions,
one horizon, the fixed-size visited store, CMA-ES, state copies, no process-wide side effects, classic control."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from support.rollouts import eager_and_compiled

from sim2real.agents.pilco.agent import PilcoAgent, make_agent
from sim2real.agents.pilco.model import DropoutDynamics, freeze_dynamics
from sim2real.agents.pilco.novelty import FAR, novelty_prior
from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.policy import Policy
from sim2real.agents.pilco.rollout import (
    CommonNoise,
    RolloutProblem,
    RolloutSettings,
    expected_return,
    jitter_ladder,
)
from sim2real.agents.pilco.search import CmaesSettings, cmaes_search
from sim2real.envs.classic_control import cartpole, pendulum
from sim2real.envs.task_model import TaskModel, arena_task_model
from sim2real.experiment.factory import build_arena_env

FAST = {"model_iterations": 30, "policy_iterations": 5, "particles": 8, "hidden": [16, 16], "compile": "false"}


def constant_drift_model(step: float) -> DropoutDynamics:
    """A 1-D model whose prediction is x' = x + step whatever the action (all weights zero, delta bias = step)."""
    model = DropoutDynamics(2, 1, classes=[], hidden=[4], dropout=0.0)
    with torch.no_grad():
        for p in model.parameters():
            p.zero_()
        model.delta_head.bias.fill_(step)
        model.log_noise_std.fill_(math.log(1e-3))
    return model


def line_problem(reward, termination=None, horizon: int = 10, step: float = 1.0) -> tuple[RolloutProblem, Policy]:
    """A rollout problem on the constant-drift model, a box policy u in [-1, 1], no moment matching."""
    torch.manual_seed(0)  # the policy's initial weights: the same whichever tests ran before
    model = constant_drift_model(step)
    low, high = torch.tensor([-1.0]), torch.tensor([1.0])
    frozen = freeze_dynamics(
        model,
        torch.zeros(1),
        torch.ones(1),
        n_class_inputs=0,
        discrete_actions=False,
        action_low=low,
        action_high=high,
        min_noise_std=1e-6,
    )
    policy = Policy(1, 1, hidden=[4], discrete=False, action_low=low, action_high=high)
    settings = RolloutSettings(
        horizon=horizon,
        discount=1.0,
        moment_matching=False,
        covariance="full",
        jitter_ladder=jitter_ladder(0.0, 0),
        relaxation="expectation",
        temperature=0.5,
        categorical_inputs=False,
    )
    problem = RolloutProblem(
        model=frozen,
        reward=reward,
        termination=termination,
        prior=None,
        head=policy.head,
        policy_centre=torch.zeros(1),
        policy_gain=torch.ones(1),
        settings=settings,
    )
    return problem, policy


def zero_noise(horizon: int, particles: int = 4) -> CommonNoise:
    return CommonNoise(
        start_states=torch.zeros(particles, 1),
        start_classes=torch.zeros(particles, 0, dtype=torch.long),
        masks=[torch.ones(particles, 4)],
        resample=torch.zeros(horizon, particles, 1),
        gumbel=None,
    )


def test_termination_stops_the_reward_and_survival_counts():
    def one(state, action, next_state, class_probs):
        return torch.ones_like(next_state[..., 0])

    def beyond(state, action, next_state, class_probs):  # a hard edge: no gradient, but reward stops
        return (next_state[..., 0] > 2.5).float()

    problem, policy = line_problem(one, beyond, horizon=10)
    objective = expected_return(problem, policy.population(), zero_noise(10)).objective
    assert objective.item() == pytest.approx(3.0, abs=1e-4)  # x = 1, 2, 3: the step to 3 ends the episode
    problem, policy = line_problem(one, None, horizon=10)
    assert expected_return(problem, policy.population(), zero_noise(10)).objective.item() == pytest.approx(10.0)


def test_reward_sees_state_action_and_next_state():
    seen = {}

    def reward(state, action, next_state, class_probs):
        seen.update(state=state, action=action, next_state=next_state)
        return -(action[..., 0] ** 2)  # an action cost, like Pendulum's 0.001 u^2

    problem, policy = line_problem(reward, horizon=3)
    with torch.no_grad():
        policy.net[-1].weight.zero_()
        policy.net[-1].bias.fill_(0.5)  # u = tanh(0.5): a constant action
    objective = expected_return(problem, policy.population(), zero_noise(3)).objective
    assert objective.item() == pytest.approx(-3 * math.tanh(0.5) ** 2, rel=1e-5)
    assert torch.allclose(seen["next_state"] - seen["state"], torch.ones(()))  # the step before the last: 1 -> 2
    objective.sum().backward()
    assert policy.net[-1].bias.grad.item() < 0  # ascent lowers the bias: it pushes u towards 0


class Drift(gym.Env):
    """x' = x + a (Box action in [-1, 1]); random starts in [2, 3]; 5 steps."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(2.0, 3.0)), 0
        return np.array([self.x], np.float32), {}

    def step(self, action):
        self.x += float(np.clip(action, -1, 1)[0])
        self.t += 1
        return np.array([self.x], np.float32), -abs(self.x), False, self.t >= 5, {}


def drift_task(start="observed", episode_length: int = 5) -> TaskModel:
    def reward(state, action, next_state, class_probs):
        return -next_state[..., 0].abs()

    return TaskModel(reward=reward, episode_length=episode_length, start=start, name="drift")


def _play(env: gym.Env, agent: PilcoAgent, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        action = agent.act(obs, True)
        nxt, reward, terminated, truncated, _ = env.step(action)
        agent.observe(obs, action, reward, nxt, terminated, truncated)
        obs, done = nxt, terminated or truncated
    agent.end_episode()


@pytest.mark.parametrize("choice", ["observed", "gaussian", "task"])
def test_start_distribution_choices(choice):
    def sampler(n, generator):
        return torch.full((n, 1), -7.0)  # the task's own start distribution: a point far from the data

    env = Drift()
    agent = make_agent(PilcoParams(**FAST, start_distribution=choice), env, seed=0, task=drift_task(sampler))
    _play(env, agent, seed=0)
    _play(env, agent, seed=1)
    starts = agent.draw_noise().start_states[:, 0]
    observed = {float(ep["obs"][0, 0]) for ep in agent.episodes}
    if choice == "observed":
        assert {float(s) for s in starts} <= observed
    elif choice == "gaussian":
        assert starts.unique().numel() == len(starts)  # fresh draws, not the observed two
        assert 0.0 < float(starts.mean()) < 5.0
    else:
        assert torch.equal(starts, torch.full((8,), -7.0))


def test_start_distribution_task_needs_a_sampler():
    with pytest.raises(ValueError, match="start_distribution = task"):
        make_agent(PilcoParams(**FAST, start_distribution="task"), Drift(), seed=0, task=drift_task("observed"))


def test_one_horizon_the_episode_length_by_default_and_never_beyond_it():
    agent = make_agent(PilcoParams(**FAST), Drift(), seed=0, task=drift_task())
    assert agent.horizon == 5
    assert make_agent(PilcoParams(**FAST, horizon=3), Drift(), 0, task=drift_task()).horizon == 3
    with pytest.raises(ValueError, match="horizon = 6 exceeds"):
        make_agent(PilcoParams(**FAST, horizon=6), Drift(), seed=0, task=drift_task())


def test_visited_store_matches_the_exact_novelty_until_full():
    gen = torch.Generator().manual_seed(0)
    visited = torch.rand(50, 2, generator=gen) * 2 - 1
    centre, scale, lengthscale = torch.tensor([0.5, -1.0]), torch.tensor([2.0, 3.0]), 0.1
    prior = novelty_prior(
        visited, centre=centre, scale=scale, lengthscale=lengthscale, capacity=64, class_prior=[torch.ones(2) / 2]
    )
    assert prior.store.count == 50 and prior.store.resolution == 0.0
    assert torch.all(prior.store.points[50:] == FAR)
    raw = torch.rand(40, 2, generator=gen) * 2 - 1
    queries = raw * scale + centre  # raw states whose scaled values are ``raw``
    exact = torch.exp(-0.5 * torch.cdist(raw, visited).pow(2).min(-1).values / lengthscale**2)
    assert torch.allclose(prior.similarity(queries), exact, atol=1e-4)
    full = novelty_prior(
        visited, centre=centre, scale=scale, lengthscale=lengthscale, capacity=16, class_prior=[torch.ones(2) / 2]
    )
    assert full.store.count <= 16 and full.store.resolution > 0  # merged on a grid once over capacity


def test_cmaes_improves_the_objective_on_a_synthetic_task():
    def reward(state, action, next_state, class_probs):
        return -((action[..., 0] - 0.6) ** 2)  # the best constant action is 0.6

    problem, policy = line_problem(reward, horizon=3)
    noise = zero_noise(3)

    def evaluate(params, noise_):
        return expected_return(problem, params, noise_)

    before = float(expected_return(problem, policy.population(), noise).objective.detach())
    settings = CmaesSettings(popsize=8, sigma0=0.5, generations=25, restarts=0, crn_steps=25)
    stats = cmaes_search(
        policy=policy, evaluate=evaluate, draw_noise=lambda: noise, settings=settings, rng=np.random.default_rng(0)
    )
    after = float(expected_return(problem, policy.population(), noise).objective.detach())
    assert after > before + 0.2 and after > -0.05, (before, after)
    assert stats.evaluations == 25 * 8 + 2  # the population of every generation, the start and the final mean


def test_cmaes_leaves_numpys_global_generator_alone():
    np.random.seed(123)
    expected = np.random.random()
    np.random.seed(123)
    env = Drift()
    agent = make_agent(
        PilcoParams(**FAST, optimizer="cmaes", cmaes_generations=3, policy_hidden=[4], random_episodes=1),
        env,
        seed=0,
        task=drift_task(),
    )
    _play(env, agent, seed=0)
    _play(env, agent, seed=1)
    assert np.random.random() == expected


def test_load_state_dict_copies_and_constructors_leave_torch_alone():
    threads = torch.get_num_threads()
    env = Drift()
    agent = make_agent(PilcoParams(**FAST, random_episodes=1), env, seed=0, task=drift_task())
    assert torch.get_num_threads() == threads
    _play(env, agent, seed=0)
    _play(env, agent, seed=1)
    state = agent.state_dict()
    scores = []
    for _ in range(2):  # reloading the same in-memory dict twice must give the same objective
        agent.load_state_dict(state)
        _play(env, agent, seed=5)
        scores.append(agent.policy.flat())
    assert torch.equal(scores[0], scores[1])


def test_task_model_rejects_bad_fields():
    with pytest.raises(ValueError, match="episode_length"):
        TaskModel(reward=lambda *a: 0, episode_length=0)
    with pytest.raises(ValueError, match="start"):
        TaskModel(reward=lambda *a: 0, episode_length=5, start="uniform")
    with pytest.raises(TypeError, match="reward"):
        TaskModel(reward=None, episode_length=5)


def test_pendulum_task_model_reproduces_the_env_reward_and_starts():
    env = gym.make("Pendulum-v1")
    task = pendulum()
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        action = rng.uniform(-2, 2, 1).astype(np.float32)
        nxt, reward, *_ = env.step(action)
        got = task.reward(torch.as_tensor(obs), torch.as_tensor(action), torch.as_tensor(nxt), [])
        assert float(got) == pytest.approx(reward, rel=1e-4, abs=1e-4)
        obs = nxt
    starts = task.start(1000, torch.Generator().manual_seed(0))
    assert torch.allclose(starts[:, 0] ** 2 + starts[:, 1] ** 2, torch.ones(1000), atol=1e-5)
    assert starts[:, 2].abs().max() <= 1.0 and starts[:, 1].min() < -0.9 and starts[:, 0].min() < -0.9


def test_cartpole_task_model_ends_where_the_env_ends():
    env = gym.make("CartPole-v1")
    task = cartpole()
    obs, _ = env.reset(seed=0)
    done, steps = False, 0
    while not done:
        nxt, _, terminated, truncated, _ = env.step(1)  # always push right: the pole falls
        ended = float(task.termination(torch.as_tensor(obs), torch.ones(2), torch.as_tensor(nxt), []))
        assert ended > 0.5 if terminated else ended < 0.5
        obs, done, steps = nxt, terminated or truncated, steps + 1
    assert terminated and steps < 100


@pytest.mark.parametrize(
    "backend",
    [
        "aot_eager",  # the whole rollout traced as one graph with its backward (branch-free: fullgraph), seconds
        pytest.param("inductor", marks=pytest.mark.slow),  # generated C++ kernels: a cold compile takes a minute
    ],
)
def test_compiled_and_eager_rollouts_agree(tmp_path, backend):
    from sim2real.agents.pilco.compiled import RolloutRunner, compiler_available

    if backend == "inductor" and not compiler_available():
        pytest.skip("torch.compile needs a C++ compiler")

    def reward(state, action, next_state, class_probs):
        return -(next_state[..., 0] ** 2) - 0.1 * action[..., 0] ** 2

    def ends(state, action, next_state, class_probs):
        return torch.sigmoid((next_state[..., 0].abs() - 4.0) / 0.1)

    problem, policy = line_problem(reward, ends, horizon=3, step=0.5)
    noise = zero_noise(3)
    noise.resample.normal_(generator=torch.Generator().manual_seed(0))
    runner = RolloutRunner(mode="true", cache_dir=str(tmp_path / "inductor"), steps_per_episode=0, backend=backend)
    (eager, eager_grad), (compiled, compiled_grad) = eager_and_compiled(problem, policy, noise, runner)
    assert runner.compiled and runner.new_graphs == 1
    if backend == "inductor":  # algo.compile_cache is where the kernels went, though an optimiser existed before
        assert any((tmp_path / "inductor").rglob("*.py"))
    assert torch.allclose(eager, compiled, rtol=1e-5, atol=1e-6)
    assert torch.allclose(eager_grad, compiled_grad, rtol=1e-4, atol=1e-6)


def test_feasible_states_keep_a_move_that_would_leave_them_in_place():
    def position(state, action, next_state, class_probs):
        return next_state[..., 0]

    problem, policy = line_problem(position, horizon=5)  # drifts +1 per step: x = 1 .. 5
    assert expected_return(problem, policy.population(), zero_noise(5)).objective.item() == pytest.approx(15.0)
    walled = dataclasses.replace(problem, feasible=lambda state: (state[..., 0] <= 2.5).float())
    objective = expected_return(walled, policy.population(), zero_noise(5)).objective.item()
    assert objective == pytest.approx(1 + 2 + 2 + 2 + 2)  # the wall beyond x = 2.5 holds the state at 2


def test_arena_free_cell_lookup_follows_the_map():
    env = build_arena_env(case="1v2", backend="sim")
    grid = env.unwrapped.world.grid
    feasible = arena_task_model(env).feasible
    assert feasible is not None
    cells = [(r, c) for r in range(grid.shape[0]) for c in range(grid.shape[1])]
    centres = torch.tensor([grid.centre(cell) for cell in cells], dtype=torch.float32)
    expected = torch.tensor([float(grid.is_free(cell)) for cell in cells])
    assert torch.equal(feasible(centres), expected) and 0 < expected.sum() < len(cells)
    outside = torch.tensor([[-0.5, 0.5], [0.5, 99.0], [float("nan"), 0.5]])
    assert torch.equal(feasible(outside), torch.zeros(3))


def test_kernel_class_estimate_is_the_observed_frequency_near_the_data():
    visited = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    classes = torch.tensor([[2], [2], [2], [1], [0]])
    prior = novelty_prior(
        visited,
        centre=torch.zeros(2),
        scale=torch.ones(2),
        lengthscale=0.05,
        capacity=8,
        class_prior=[torch.full((3,), 1 / 3)],
        visited_classes=classes,
        class_sizes=[3],
    )
    k, (estimate,) = prior.observed_classes(torch.tensor([[0.0, 0.0], [1.0, 1.0], [0.5, -0.5]]))
    assert torch.allclose(k, torch.tensor([1.0, 1.0, 0.0]), atol=1e-6)
    assert torch.allclose(estimate[0], torch.tensor([0.0, 0.25, 0.75])) and estimate[1, 0] == 1.0
    probs = [torch.full((3, 1, 3), 0.5)]  # the network's heads are not used near the data
    blended = prior.blend(torch.tensor([[[0.0, 0.0]], [[1.0, 1.0]], [[0.5, -0.5]]]), probs)[0][:, 0]
    assert torch.allclose(blended[0], estimate[0]) and torch.allclose(blended[2], torch.full((3,), 1 / 3))
    merged = novelty_prior(
        torch.rand(40, 2), centre=torch.zeros(2), scale=torch.ones(2), lengthscale=0.05, capacity=4,
        class_prior=[torch.full((3,), 1 / 3)], visited_classes=torch.randint(3, (40, 1)), class_sizes=[3],
    )  # fmt: skip
    assert merged.store.class_counts is not None and merged.store.class_counts[0].sum() == 40


def test_newer_observations_outweigh_older_ones_at_the_same_place():
    visited, classes = torch.zeros(3, 1), torch.tensor([[2], [2], [1]])  # class 2 twice long ago, then class 1
    prior = novelty_prior(
        visited, centre=torch.zeros(1), scale=torch.ones(1), lengthscale=0.1, capacity=4,
        class_prior=[torch.full((3,), 1 / 3)], visited_classes=classes, class_sizes=[3],
        class_weights=torch.tensor([0.125, 0.125, 1.0]),
    )  # fmt: skip
    _, (estimate,) = prior.observed_classes(torch.zeros(1, 1))
    assert torch.allclose(estimate[0], torch.tensor([0.0, 0.8, 0.2]))


def test_class_weights_decay_per_episode_of_age():
    env = build_arena_env(case="1v1", backend="sim")
    agent = make_agent(PilcoParams(**FAST, class_decay=0.5), env, seed=0)
    agent.episodes = [{"obs": np.zeros((2, 9)), "next_obs": np.zeros((2, 9))} for _ in range(3)]
    weights = agent._class_weights()  # the reset and two next states per episode, oldest first
    assert torch.allclose(weights, torch.tensor([0.25] * 3 + [0.5] * 3 + [1.0] * 3))


def test_arena_rollout_with_the_kernel_and_the_map_traces_as_one_graph(tmp_path):
    """The arena's defaults (kernel class estimate, the map's free cells) compile (aot_eager) to the eager result."""
    from sim2real.agents.pilco.compiled import RolloutRunner
    from sim2real.experiment.runner.episode import run_episode

    env = build_arena_env(case="1v2", backend="sim")
    agent = make_agent(PilcoParams(**FAST), env, seed=0)
    assert agent.params.class_estimate == "kernel" and agent.params.known_feasible
    for episode in range(3):  # two random episodes, then one fit and search
        run_episode(env, agent, learn=True, seed=0 if episode == 0 else None)
    problem = agent.rollout_problem()
    assert problem.feasible is not None and problem.prior is not None and problem.prior.kernel_classes
    noise = agent.draw_noise()
    runner = RolloutRunner(mode="true", cache_dir=str(tmp_path / "cache"), steps_per_episode=0, backend="aot_eager")
    (eager, eager_grad), (compiled, compiled_grad) = eager_and_compiled(problem, agent.policy, noise, runner)
    assert runner.compiled and 0.0 < float(eager) <= 10.0
    assert torch.allclose(eager, compiled, rtol=1e-5, atol=1e-6)
    assert torch.allclose(eager_grad, compiled_grad, rtol=1e-4, atol=1e-5)
