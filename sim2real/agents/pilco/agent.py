"""Deep PILCO as a :class:`sim2real.agents.base.Agent`: act greedily (or sampled), learn in ``end_episode``."""

from __future__ import annotations

import copy
import dataclasses
import logging
import random
import time
from enum import StrEnum
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch

from sim2real.agents.base import Preparation, RecordedRun
from sim2real.agents.pilco.compiled import RolloutRunner
from sim2real.agents.pilco.data import RecordedSteps, seed_episodes
from sim2real.agents.pilco.model import DropoutDynamics, TransitionBatch, fit_model, freeze_dynamics, state_change
from sim2real.agents.pilco.novelty import NoveltyPrior, novelty_prior
from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.policy import Policy, StateScaler
from sim2real.agents.pilco.rollout import (
    CommonNoise,
    RolloutProblem,
    RolloutSettings,
    draw_common_noise,
    expected_return,
    jitter_ladder,
    model_inputs,
    one_hot_classes,
    policy_inputs,
)
from sim2real.agents.pilco.search import (
    CmaesSettings,
    SearchStats,
    adam_search,
    cmaes_search,
    default_popsize,
    intra_op_threads,
)
from sim2real.agents.pilco.signal import reward_signal
from sim2real.agents.pilco.spec import PilcoSpec, arena_task, is_arena_env, task_for_env
from sim2real.envs.task_model import TaskModel

STATE_FORMAT = "sim2real.pilco/1"  #: tag of :meth:`PilcoAgent.state_dict`, found again by ``algo.init_from``
#: the reward-signal check reads at most this many of the newest transitions
SIGNAL_TRANSITIONS = 20_000
log = logging.getLogger("sim2real.agents.pilco")


class PolicyShape(NamedTuple):
    """What every fresh policy of one agent looks like."""

    n_inputs: int  #: scaled continuous state dims (+ class probabilities with categorical_inputs)
    n_outputs: int  #: Discrete(n): n action probabilities; Box: the action's size
    discrete: bool
    action_low: torch.Tensor | None  #: (Da,) box bounds, env units; None for discrete actions
    action_high: torch.Tensor | None


class PilcoAgent:
    """Deep PILCO on a :class:`PilcoSpec`.

    The data set is a list of episodes, each a dict of numpy arrays ``obs`` (T, D), ``actions`` (T,) or (T, Da),
    ``next_obs`` (T, D), ``rewards`` (T,). After ``random_episodes`` episodes of random actions, every
    :meth:`end_episode` refits the (warm-started) model and searches a policy on the particle objective (Adam or
    CMA-ES). Construction changes no process-wide torch state (threads, denormals): the runner sets those.

    State scaling: the continuous state is mapped by (s - centre) / scale to about [-1, 1] for the model's and the
    policy's inputs, from ``TaskModel.state_scale`` when given, else the observation space's bounds where they are
    finite, else the data's mean and standard deviation at the first model fit (fixed from then on).
    """

    def __init__(self, *, params: PilcoParams, task: PilcoSpec, seed: int) -> None:
        self.params = params
        self.task = task
        self.horizon = params.horizon or task.episode_length
        if self.horizon > task.episode_length:
            raise ValueError(f"algo.horizon = {params.horizon} exceeds the task's episode length {task.episode_length}")
        self.start_kind = task.start_kind(params.start_distribution)
        #: the angles whose change the model learns (continuous-dim positions): the task's, with algo.angle_change
        self.angle_pairs = task.angle_pairs if params.angle_change else ()
        self.generator = torch.Generator().manual_seed(int(seed))
        self.rng = np.random.default_rng(seed)
        n_cont, classes = len(task.continuous_dims), task.classes
        cat_in = sum(classes) if params.categorical_inputs else 0
        space = task.action_space
        self.n_actions: int | None  # Discrete(n): n; Box: None
        low: torch.Tensor | None
        high: torch.Tensor | None
        if isinstance(space, gym.spaces.Discrete):
            self.n_actions, action_enc, low, high = int(space.n), int(space.n), None, None
        else:
            self.n_actions, action_enc = None, int(np.prod(space.shape))
            low, high = torch.as_tensor(space.low).flatten(), torch.as_tensor(space.high).flatten()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            self.model = DropoutDynamics(
                n_cont + cat_in + action_enc,
                n_cont,
                classes=classes,
                hidden=params.hidden,
                dropout=params.dropout,
                class_input=params.class_input,
                class_hidden=params.class_hidden,
            )
        self.policy_shape = PolicyShape(
            n_inputs=n_cont + cat_in,
            n_outputs=self.n_actions or action_enc,
            discrete=task.discrete,
            action_low=low,
            action_high=high,
        )
        self.policy = self._new_policy()
        self.scaler = StateScaler(n_cont)
        if (bounds := task.scale_bounds()) is not None:
            low_s, high_s = (torch.as_tensor(b, dtype=torch.float32) for b in bounds)
            self.scaler.set((low_s + high_s) / 2.0, (high_s - low_s) / 2.0)
        self.model_opt = torch.optim.Adam(
            self.model.parameters(), lr=params.model_lr, weight_decay=params.weight_decay, fused=True
        )
        self.policy_opt = torch.optim.Adam(self.policy.parameters(), lr=params.policy_lr, fused=True)
        self.episodes: list[dict[str, np.ndarray]] = []
        self.current: list[tuple[np.ndarray, Any, float, np.ndarray]] = []
        self.learn_steps = 0
        self.warned_flat_reward = False
        self.settings = RolloutSettings(
            horizon=self.horizon,
            discount=params.discount,
            moment_matching=params.moment_matching,
            covariance=params.covariance,
            jitter_ladder=jitter_ladder(params.jitter, params.max_jitter_tries),
            relaxation=params.relaxation,
            temperature=params.gumbel_temperature,
            categorical_inputs=params.categorical_inputs,
        )
        if params.optimizer == "adam":  # one candidate per step, with its backward pass
            candidate_steps = params.policy_iterations * self.horizon
        else:  # a whole population per generation
            popsize = params.cmaes_popsize or default_popsize(self.policy.n_parameters)
            candidate_steps = params.cmaes_generations * self.horizon * popsize
        self.runner = RolloutRunner(
            mode=params.compile, cache_dir=params.compile_cache, steps_per_episode=candidate_steps
        )

    def warm_start(self, run: RecordedRun, *, with_model: bool) -> None:
        """Seed the data set from an earlier run (``algo.init_from``): its Deep PILCO state (the exact data set;
        also the model when ``with_model``) or else its recorded train steps. Seeded episodes count towards
        ``random_episodes``. The runner reads the run (:mod:`sim2real.experiment.runner.warm_start`)."""
        episodes, model_state = seed_episodes(
            task=self.task,
            state_format=STATE_FORMAT,
            agent_state=run.agent_state,
            steps=None if run.steps is None else RecordedSteps.from_columns(run.steps),
            with_model=with_model,
            source=run.source,
        )
        self.episodes.extend(episodes)
        if model_state is not None:
            self.model.load_state_dict(model_state)

    # --- Agent protocol (and Preparable) ---

    def prepare(self) -> Preparation:
        """Compile the rollout for this run's shapes now (when ``algo.compile`` compiles), so that no episode pays
        for it: the runner calls this during set-up. Uses a copy of the policy, a stand-in visited-state store and
        its own noise; no random state (the agent's or the global generators) and no learned value changes."""
        if not self.runner.compiled:
            return Preparation()
        p = self.params
        problem = self.rollout_problem(visited=self._stand_in_visited())
        starts = torch.zeros(p.particles, len(self.task.continuous_dims))
        classes = torch.zeros(p.particles, len(self.task.classes), dtype=torch.int64)
        action_noise = self.n_actions if p.relaxation == "gumbel" and self.task.discrete else None
        generator = torch.Generator().manual_seed(0)
        noise = draw_common_noise(
            starts, classes, model=self.model, horizon=self.horizon, n_actions=action_noise, generator=generator
        )
        policy = copy.deepcopy(self.policy)
        if p.optimizer == "adam":  # one policy with its backward pass
            populations, grad = [policy.population()], True
        else:  # CMA-ES scores a population per generation (doubled per restart) and single means, no gradients
            popsize = p.cmaes_popsize or default_popsize(policy.n_parameters)
            sizes = [1] + [popsize * 2**r for r in range(p.cmaes_restarts + 1)]
            populations, grad = [policy.unflatten(policy.flat().expand(n, -1)) for n in sizes], False
        python_state, numpy_state = random.getstate(), np.random.get_state()
        try:
            with torch.random.fork_rng(devices=[]), intra_op_threads(p.workers):
                return self.runner.prepare(problem, populations, noise, grad=grad)
        finally:
            random.setstate(python_state)
            np.random.set_state(numpy_state)

    def _stand_in_visited(self) -> np.ndarray:
        """One observation (zeros), for a visited-state store of the run's fixed shape before any data exists."""
        return np.zeros((1, *self.task.observation_space.shape), dtype=np.float32)

    def act(self, obs: np.ndarray, explore: bool) -> int | np.ndarray:
        """A move for ``obs``: random during the first ``random_episodes`` training episodes, then the policy."""
        if explore and len(self.episodes) < self.params.random_episodes:
            space = self.task.action_space
            if isinstance(space, gym.spaces.Discrete):
                return int(self.rng.integers(int(space.n)))
            return np.asarray(self.rng.uniform(space.low, space.high), dtype=space.dtype)
        with torch.no_grad():
            out = self.policy(self._policy_input(obs))[0]
        if not self.task.discrete:
            return out.numpy().astype(self.task.action_space.dtype).reshape(self.task.action_space.shape)
        probs = out.double().numpy()
        if explore and self.params.execution == "sample":
            return int(self.rng.choice(len(probs), p=probs / probs.sum()))
        return int(np.argmax(probs))

    def observe(
        self, obs: np.ndarray, action: Any, reward: float, next_obs: np.ndarray, terminated: bool, truncated: bool
    ) -> None:
        """Record one training transition; learning waits for :meth:`end_episode`."""
        self.current.append((np.asarray(obs, np.float32), action, float(reward), np.asarray(next_obs, np.float32)))

    def end_episode(self) -> dict[str, float]:
        """Store the episode; after the random phase refit the model and improve the policy. Diagnostics out."""
        if self.current:
            self.episodes.append(self._episode_arrays(self.current))
            self.current = []
        if len(self.episodes) < self.params.random_episodes:
            return {"learned": 0.0}
        start = time.perf_counter()
        info = self._fit_model()
        info["model_fit_s"] = time.perf_counter() - start
        info.update(self._check_reward_signal())
        start = time.perf_counter()
        with intra_op_threads(self.params.workers):
            info.update(self._improve_policy())
        info["policy_s"] = time.perf_counter() - start
        info["learned"] = 1.0
        self.learn_steps += 1
        return info

    def state_dict(self) -> dict[str, Any]:
        """A snapshot (copies, not references to the live tensors) of everything needed to continue exactly."""
        return copy.deepcopy(self._state())

    def _state(self) -> dict[str, Any]:
        return {
            "format": STATE_FORMAT,
            # plain values (choices as their strings): a checkpoint does not depend on the enum classes
            "params": {k: str(v) if isinstance(v, StrEnum) else v for k, v in dataclasses.asdict(self.params).items()},
            "model": self.model.state_dict(),
            "policy": self.policy.state_dict(),
            "scaler": self.scaler.state_dict(),
            "model_opt": self.model_opt.state_dict(),
            "policy_opt": self.policy_opt.state_dict(),
            "episodes": self.episodes,
            "current": list(self.current),
            "learn_steps": self.learn_steps,
            "torch_rng": self.generator.get_state(),
            "numpy_rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; everything is copied (the dict passed in is never aliased or changed)."""
        if state.get("format") != STATE_FORMAT:
            raise ValueError(f"not a Deep PILCO state (format {state.get('format')!r}, expected {STATE_FORMAT!r})")
        state = copy.deepcopy(state)
        self.model.load_state_dict(state["model"])
        self.policy.load_state_dict(state["policy"])
        self.scaler.load_state_dict(state["scaler"])
        self.model_opt.load_state_dict(state["model_opt"])
        self.policy_opt.load_state_dict(state["policy_opt"])
        self.episodes = [{k: np.array(v) for k, v in ep.items()} for ep in state["episodes"]]
        self.current = list(state["current"])
        self.learn_steps = int(state["learn_steps"])
        self.generator.set_state(state["torch_rng"])
        self.rng.bit_generator.state = state["numpy_rng"]

    # --- learning ---

    def _fit_model(self) -> dict[str, float]:
        data = self._training_batch()
        info = fit_model(
            self.model,
            self.model_opt,
            data,
            iterations=self.params.model_iterations,
            batch_size=self.params.model_batch,
            min_std=self.params.min_noise_std,
            generator=self.generator,
        )
        info["transitions"] = float(data.inputs.shape[0])
        return info

    def _check_reward_signal(self) -> dict[str, float]:
        """How much the reward varies with the state and with the action over the data (diagnostics), with a
        warning (once per agent) when the state barely moves it: a sparse reward out of the planner's sight.
        Not with the novelty prior, whose optimism is what explores where the data show no reward."""
        episodes = self._model_episodes()
        obs, actions, next_obs = (
            np.concatenate([ep[key] for ep in episodes])[-SIGNAL_TRANSITIONS:] for key in ("obs", "actions", "next_obs")
        )
        signal = reward_signal(self.task, obs, actions, next_obs, self.n_actions)
        if signal.flat and self._novelty_prior_off() and not self.warned_flat_reward:
            log.warning(signal.message(self.horizon))
            self.warned_flat_reward = True
        return {"reward_state_spread": signal.state, "reward_action_spread": signal.action}

    def _novelty_prior_off(self) -> bool:
        return self.params.novelty_lengthscale <= 0 or not self.task.classes

    def _improve_policy(self) -> dict[str, float]:
        """Search a policy (``1 + policy_restarts`` runs); the best of them and the incumbent on fresh noise wins."""
        p = self.params
        problem = self.rollout_problem()
        incumbent = self.policy.flat() if p.keep_incumbent and self.learn_steps > 0 else None
        evaluate, graphs = self.runner.evaluator(problem), self.runner.new_graphs
        runs: list[tuple[torch.Tensor, SearchStats]] = []
        for run in range(1 + p.policy_restarts):
            if p.policy_reset or run > 0:  # run 0 warm-starts from the current policy unless policy_reset
                self.policy.load_state_dict(self._new_policy().state_dict())
                self.policy_opt = torch.optim.Adam(self.policy.parameters(), lr=p.policy_lr, fused=True)
            stats = self._search(evaluate)
            runs.append((self.policy.flat(), stats))
        candidates = [flat for flat, _ in runs] + ([incumbent] if incumbent is not None else [])
        best = self._best_candidate(candidates, problem, runs[-1][1]) if len(candidates) > 1 else 0
        self.policy.load_flat(candidates[best])
        stats = runs[min(best, len(runs) - 1)][1]
        for _, other in runs:
            if other is not stats:
                stats.jitter_retries += other.jitter_retries
                stats.cholesky_failures += other.cholesky_failures
        return {
            **stats.diagnostics(),
            "policy_kept_incumbent": float(best == len(runs)),
            "policy_best_run": float(best if best < len(runs) else -1),
            "compiled": float(self.runner.compiled),
            # a graph compiled inside this episode (0 once prepare() compiled the run's shapes): the first step of
            # the search holds it (or the cache load), forward + backward
            "compile_s": runs[0][1].first_step_s if self.runner.new_graphs > graphs else 0.0,
        }

    def _search(self, evaluate) -> SearchStats:
        """One policy search from the current policy: Adam or CMA-ES (``algo.optimizer``)."""
        p = self.params
        if p.optimizer == "adam":
            return adam_search(
                policy=self.policy,
                optimiser=self.policy_opt,
                evaluate=evaluate,
                draw_noise=self.draw_noise,
                iterations=p.policy_iterations,
                crn_steps=p.crn_steps,
                grad_clip=p.grad_clip,
            )
        settings = CmaesSettings(
            popsize=p.cmaes_popsize,
            sigma0=p.cmaes_sigma0,
            generations=p.cmaes_generations,
            restarts=p.cmaes_restarts,
            crn_steps=p.crn_steps,
        )
        return cmaes_search(
            policy=self.policy, evaluate=evaluate, draw_noise=self.draw_noise, settings=settings, rng=self.rng
        )

    def _best_candidate(self, candidates: list[torch.Tensor], problem: RolloutProblem, stats: SearchStats) -> int:
        """Index of the best flat policy, all scored on the same fresh noise in one batched rollout (ties: first).

        A search is one local optimum of a noisy objective: now and then it is worse than the policy that earned
        the last episode's reward (the incumbent, last) or than another run, and this guards against it. With
        ``compare_starts: distribution`` the candidates are compared on ``compare_particles`` starts (default K) from
        the start distribution alone, where an episode and its test begin; with ``search`` on the search's own draw.
        """
        p = self.params
        if p.compare_starts == "search":
            noise = self.draw_noise()
        else:
            noise = self.draw_noise(visited=False, particles=p.compare_particles)
        with torch.no_grad():
            result = expected_return(problem, self.policy.unflatten(torch.stack(candidates)), noise)
        stats.count(result)
        scores = result.objective.tolist()
        return max(range(len(scores)), key=lambda i: (scores[i], -i))

    def rollout_problem(self, visited: np.ndarray | None = None) -> RolloutProblem:
        """The frozen model, task functions and policy input map of this episode's policy search; ``visited``: the
        novelty prior's visited observations (default: the data set's)."""
        model, scaler = self.model, self.scaler
        n_class_inputs = sum(self.task.classes) if self.params.categorical_inputs else 0
        policy = self.policy
        frozen = freeze_dynamics(
            model,
            scaler.centre,
            scaler.scale,
            n_class_inputs=n_class_inputs,
            discrete_actions=self.task.discrete,
            action_low=None if self.task.discrete else policy.action_low,
            action_high=None if self.task.discrete else policy.action_high,
            min_noise_std=self.params.min_noise_std,
            noise_std=self._residual_noise(),
            angle_pairs=self.angle_pairs,
            angle_noise_placement=str(self.params.angle_noise),
        )
        gain = self.params.policy_input_gain
        centre = torch.cat([scaler.centre, torch.zeros(n_class_inputs)])
        policy_gain = torch.cat([gain / scaler.scale, torch.full((n_class_inputs,), gain)])
        return RolloutProblem(
            model=frozen,
            reward=self.task.model.reward,
            termination=self.task.model.termination,
            prior=self._novelty_prior(visited),
            feasible=self.task.model.feasible if self.params.known_feasible else None,
            head=policy.head,
            policy_centre=centre,
            policy_gain=policy_gain,
            settings=self.settings,
        )

    def _residual_noise(self) -> torch.Tensor | None:
        """The mean network's RMS error (Dc,) on the data set, normalised delta units, with ``algo.noise:
        residual``; else None, the learned noise (also before any data: set-up's compile)."""
        if self.params.noise != "residual" or not self._model_episodes():
            return None
        return self.model.residual_std(self._training_batch())

    def draw_noise(self, *, visited: bool = True, particles: int | None = None) -> CommonNoise:
        """Fresh common random numbers: start particles, masks, resampling noise. The K starts of
        :meth:`_start_particles` (``start_visited`` of them visited states), or with ``visited=False`` ``particles``
        starts (default K) all from the start distribution."""
        p = self.params
        if visited:
            starts, classes = self._start_particles()
        else:
            starts, classes = self._distribution_starts(particles or p.particles)
        action_noise = self.n_actions if p.relaxation == "gumbel" and self.task.discrete else None
        return draw_common_noise(
            starts, classes, model=self.model, horizon=self.horizon, n_actions=action_noise, generator=self.generator
        )

    def _start_particles(self) -> tuple[torch.Tensor, torch.Tensor]:
        """K start states (K, Dc) and classes (K, n_categorical): ``start_visited`` of them visited states of the
        data set (any step of any episode the model learns from), the rest from the start distribution."""
        k = self.params.particles
        n_visited = round(k * self.params.start_visited)
        cont, classes = self._distribution_starts(k - n_visited)
        if n_visited == 0:
            return cont, classes
        visited = np.concatenate([ep["obs"] for ep in self._model_episodes()])
        rows = torch.randint(len(visited), (n_visited,), generator=self.generator).numpy()
        visited_cont, visited_classes = (torch.as_tensor(a) for a in self.task.split(visited[rows]))
        return torch.cat([cont, visited_cont]), torch.cat([classes, visited_classes])

    def _distribution_starts(self, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """K start states (K, Dc) and classes (K, n_categorical) from the start distribution."""
        if self.start_kind == "task":
            sampler = self.task.start_sampler("task")
            if sampler is None:
                raise ValueError(f"the task {self.task.model.name!r} supplies no start sampler")
            obs = torch.as_tensor(sampler(k, self.generator), dtype=torch.float32).reshape(k, -1)
            sampled_cont, sampled_classes = self.task.split(obs.numpy())
            return torch.as_tensor(sampled_cont), torch.as_tensor(sampled_classes)
        observed = np.stack([ep["obs"][0] for ep in self.episodes])
        cont, classes = (torch.as_tensor(a) for a in self.task.split(observed))
        if self.start_kind == "observed":
            pick = torch.randint(len(cont), (k,), generator=self.generator)
            return cont[pick], classes[pick]
        mean = cont.mean(0)
        centred = cont - mean
        cov = centred.T @ centred / max(1, len(cont) - 1) + torch.diag((1e-3 * self.scaler.scale) ** 2)
        z = torch.randn((k, cont.shape[1]), generator=self.generator)
        pick = torch.randint(len(classes), (k,), generator=self.generator)
        return mean + z @ torch.linalg.cholesky(cov).T, classes[pick]

    def _new_policy(self) -> Policy:
        """A fresh policy, initialised from the agent's torch generator (not the global RNG)."""
        shape = self.policy_shape
        seed = int(torch.randint(2**62, (1,), generator=self.generator))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return Policy(
                shape.n_inputs,
                shape.n_outputs,
                hidden=self.params.policy_hidden,
                discrete=shape.discrete,
                action_low=shape.action_low,
                action_high=shape.action_high,
                logit_bound=self.params.logit_bound,
                input_gain=self.params.policy_input_gain,
                features=str(self.params.policy_features),
                bases=self.params.policy_bases,
                squash=str(self.params.policy_squash),
            )

    def _novelty_prior(self, visited: np.ndarray | None = None) -> NoveltyPrior | None:
        """The prior over the visited observations (N, D), each counting 1 (default: every state of the data set,
        weighted by its age)."""
        if self._novelty_prior_off():
            return None
        weights = None
        if visited is None:
            visited = np.concatenate([np.concatenate([ep["obs"][:1], ep["next_obs"]]) for ep in self.episodes])
            weights = self._class_weights()
        visited_cont, visited_classes = self.task.split(visited)
        scaled = self.scaler(torch.as_tensor(visited_cont))
        kernel = self.params.class_estimate == "kernel"
        return novelty_prior(
            scaled,
            centre=self.scaler.centre,
            scale=self.scaler.scale,
            lengthscale=self.params.novelty_lengthscale,
            capacity=self.params.novelty_capacity,
            class_prior=self._class_prior(),
            visited_classes=torch.as_tensor(visited_classes, dtype=torch.int64) if kernel else None,
            class_sizes=list(self.task.classes) if kernel else None,
            class_weights=weights if kernel else None,
        )

    def _class_weights(self) -> torch.Tensor:
        """What each visited state's observed classes count, (N,): ``class_decay`` per episode of age (the newest
        episode counts 1), floored at 1e-6 so that a place seen long ago keeps its classes."""
        n = len(self.episodes)
        ages = [np.full(len(ep["next_obs"]) + 1, n - 1 - i) for i, ep in enumerate(self.episodes)]
        weights = np.maximum(self.params.class_decay ** np.concatenate(ages), 1e-6)
        return torch.as_tensor(weights, dtype=torch.float32)

    def _class_prior(self) -> list[torch.Tensor]:
        """The task's prior, moved linearly from ``optimistic_prior`` to ``class_prior`` over the decay episodes."""
        decay = self.params.novelty_decay_episodes
        weight = max(0.0, 1.0 - self.learn_steps / decay) if decay > 0 else 0.0
        pairs = zip(self.task.optimistic_prior or [], self.task.class_prior or [], strict=True)
        return [torch.as_tensor(weight * start + (1.0 - weight) * final, dtype=torch.float32) for start, final in pairs]

    # --- data ---

    def _model_episodes(self) -> list[dict[str, np.ndarray]]:
        """The episodes the model learns from: the last ``data_episodes`` (all when null)."""
        return self.episodes[-self.params.data_episodes :] if self.params.data_episodes else self.episodes

    def _training_batch(self) -> TransitionBatch:
        episodes = self._model_episodes()
        obs = np.concatenate([ep["obs"] for ep in episodes])
        next_obs = np.concatenate([ep["next_obs"] for ep in episodes])
        actions = np.concatenate([ep["actions"] for ep in episodes])
        cont, classes = (torch.as_tensor(a) for a in self.task.split(obs))
        next_cont, next_classes = (torch.as_tensor(a) for a in self.task.split(next_obs))
        if not bool(self.scaler.ready):
            self.scaler.set(cont.mean(0), cont.std(0, correction=0).clamp(min=1e-3))
        probs = one_hot_classes(classes, self.task.classes) if self.params.categorical_inputs else []
        inputs = model_inputs(self.scaler(cont), probs, self._action_encoding(actions))
        deltas = state_change(cont, next_cont, self.angle_pairs)
        return TransitionBatch(inputs, deltas, next_classes, self.scaler(next_cont))

    def _action_encoding(self, actions: np.ndarray) -> torch.Tensor:
        if self.task.discrete:
            return torch.nn.functional.one_hot(
                torch.as_tensor(actions, dtype=torch.int64), self.policy_shape.n_outputs
            ).float()
        return self.policy.scaled_action(torch.as_tensor(actions, dtype=torch.float32).reshape(len(actions), -1))

    def _policy_input(self, obs: np.ndarray) -> torch.Tensor:
        cont, classes = (torch.as_tensor(a).unsqueeze(0) for a in self.task.split(obs))
        probs = one_hot_classes(classes, self.task.classes) if self.params.categorical_inputs else []
        return policy_inputs(self.scaler(cont), probs)

    @staticmethod
    def _episode_arrays(steps: list[tuple[np.ndarray, Any, float, np.ndarray]]) -> dict[str, np.ndarray]:
        obs, actions, rewards, next_obs = zip(*steps, strict=True)
        return {
            "obs": np.stack(obs),
            "actions": np.asarray(actions),
            "rewards": np.asarray(rewards, dtype=np.float32),
            "next_obs": np.stack(next_obs),
        }


def make_agent(params: PilcoParams, env: gym.Env, seed: int, *, task: TaskModel | None = None) -> PilcoAgent:
    """Deep PILCO for ``env``: its :class:`PilcoSpec` from ``task`` (a TaskModel), or ArenaEnv's own when None."""
    if task is not None:
        pilco_task = task_for_env(env, task, params.observation_dims)
    elif is_arena_env(env):
        pilco_task = arena_task(env, params.observation_dims, params.novelty_optimism, params.novelty_optimism_start)
    else:
        raise TypeError(
            f"Deep PILCO needs the task's differentiable reward for {env}: pass task=<a TaskModel> "
            "(sim2real.envs.task_model), e.g. sim2real.envs.classic_control.pendulum()"
        )
    return PilcoAgent(params=params, task=pilco_task, seed=seed)
