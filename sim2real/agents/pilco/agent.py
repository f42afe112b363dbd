"""Deep PILCO as a :class:`sim2real.agents.base.Agent`: act greedily (or sampled), learn in ``end_episode``."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from sim2real.agents.pilco.data import load_init_run
from sim2real.agents.pilco.model import DropoutDynamics, TransitionBatch, fit_model
from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.policy import Policy, StateScaler
from sim2real.agents.pilco.rollout import (
    NoveltyPrior,
    RolloutSettings,
    RolloutStats,
    draw_common_noise,
    expected_return,
    model_inputs,
    one_hot_classes,
    policy_inputs,
)
from sim2real.agents.pilco.task import PilcoTask, arena_task, is_arena_env

STATE_FORMAT = "sim2real.pilco/1"  #: tag of :meth:`PilcoAgent.state_dict`, found again by ``algo.init_from``


class PilcoAgent:
    """Deep PILCO on a :class:`PilcoTask`.

    The data set is a list of episodes, each a dict of numpy arrays ``obs`` (T, D), ``actions`` (T,) or (T, Da),
    ``next_obs`` (T, D), ``rewards`` (T,). After ``random_episodes`` episodes of random moves, every
    :meth:`end_episode` refits the (warm-started) model and runs ``policy_iterations`` Adam steps on the particle
    objective.
    """

    def __init__(self, params: PilcoParams, task: PilcoTask, seed: int) -> None:
        torch.set_num_threads(1)
        torch.set_flush_denormal(True)  # denormal floats made the fits 2-3x slower on x86 (measured)
        self.params = params
        self.task = task
        self.generator = torch.Generator().manual_seed(int(seed))
        self.rng = np.random.default_rng(seed)
        n_cont, classes = len(task.continuous_dims), task.classes
        cat_in = sum(classes) if params.categorical_inputs else 0
        if task.discrete:
            self.n_actions, action_enc, low, high = int(task.action_space.n), int(task.action_space.n), None, None
        else:
            space = task.action_space
            self.n_actions, action_enc = None, int(np.prod(space.shape))
            low, high = torch.as_tensor(space.low).flatten(), torch.as_tensor(space.high).flatten()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            self.model = DropoutDynamics(
                n_cont + cat_in + action_enc,
                n_cont,
                classes,
                params.hidden,
                params.dropout,
                params.class_input,
                params.class_hidden,
            )
        self._policy_shape = (n_cont + cat_in, self.n_actions or action_enc, task.discrete, low, high)
        self.policy = self._new_policy()
        self.scaler = StateScaler(n_cont)
        self._init_scaler_from_bounds()
        self.model_opt = torch.optim.Adam(self.model.parameters(), lr=params.model_lr, weight_decay=params.weight_decay)
        self.policy_opt = torch.optim.Adam(self.policy.parameters(), lr=params.policy_lr)
        self.episodes: list[dict[str, np.ndarray]] = []
        self.current: list[tuple[np.ndarray, Any, float, np.ndarray]] = []
        self.learn_steps = 0
        self.settings = RolloutSettings(
            horizon=params.horizon or task.horizon,
            discount=params.discount,
            moment_matching=params.moment_matching,
            covariance=params.covariance,
            jitter=params.jitter,
            max_jitter_tries=params.max_jitter_tries,
            relaxation=params.relaxation,
            temperature=params.gumbel_temperature,
            min_noise_std=params.min_noise_std,
            categorical_inputs=params.categorical_inputs,
        )
        if params.init_from:
            episodes, model_state = load_init_run(params.init_from, task, STATE_FORMAT, params.init_model)
            self.episodes.extend(episodes)
            if model_state is not None:
                self.model.load_state_dict(model_state)

    # --- Agent protocol ---

    def act(self, obs: np.ndarray, explore: bool) -> int | np.ndarray:
        """A move for ``obs``: random during the first ``random_episodes`` training episodes, then the policy."""
        if explore and len(self.episodes) < self.params.random_episodes:
            space = self.task.action_space
            if self.task.discrete:
                return int(self.rng.integers(space.n))
            return self.rng.uniform(space.low, space.high).astype(space.dtype)
        with torch.no_grad():
            out = self.policy(self._policy_input(obs))[0]
        if not self.task.discrete:
            return out.numpy().astype(self.task.action_space.dtype)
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
        start = time.perf_counter()
        info.update(self._improve_policy())
        info["policy_s"] = time.perf_counter() - start
        info["learned"] = 1.0
        self.learn_steps += 1
        return info

    def state_dict(self) -> dict[str, Any]:
        return {
            "format": STATE_FORMAT,
            "params": dataclasses.asdict(self.params),
            "model": self.model.state_dict(),
            "policy": self.policy.state_dict(),
            "scaler": self.scaler.state_dict(),
            "model_opt": self.model_opt.state_dict(),
            "policy_opt": self.policy_opt.state_dict(),
            "episodes": [{k: v.copy() for k, v in ep.items()} for ep in self.episodes],
            "current": list(self.current),
            "learn_steps": self.learn_steps,
            "torch_rng": self.generator.get_state(),
            "numpy_rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state.get("format") != STATE_FORMAT:
            raise ValueError(f"not a Deep PILCO state (format {state.get('format')!r}, expected {STATE_FORMAT!r})")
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
            self.params.model_iterations,
            self.params.model_batch,
            self.params.min_noise_std,
            self.generator,
        )
        info["transitions"] = float(data.inputs.shape[0])
        return info

    def _improve_policy(self) -> dict[str, float]:
        p = self.params
        starts = np.stack([ep["obs"][0] for ep in self.episodes])
        start_cont, start_classes = (torch.as_tensor(a) for a in self.task.split(starts))
        stats, skipped, first, last = RolloutStats(), 0, float("nan"), float("nan")
        noise, prior = None, self._novelty_prior()
        incumbent = self._policy_snapshot() if p.keep_incumbent and self.learn_steps > 0 else None
        if p.policy_reset:
            self.policy.load_state_dict(self._new_policy().state_dict())
            self.policy_opt = torch.optim.Adam(self.policy.parameters(), lr=p.policy_lr)
        for it in range(p.policy_iterations):
            if it % p.crn_steps == 0:
                noise = draw_common_noise(
                    start_cont,
                    start_classes,
                    self.model,
                    p.particles,
                    self.settings.horizon,
                    self.n_actions if p.relaxation == "gumbel" else None,
                    self.generator,
                )
            objective = expected_return(
                self.model, self.policy, self.scaler, self.task.reward_fn, noise, self.settings, stats, prior
            )
            if not torch.isfinite(objective):
                skipped += 1
                continue
            self.policy_opt.zero_grad(set_to_none=True)
            (-objective).backward()
            norm = torch.nn.utils.clip_grad_norm_(self.policy.parameters(), p.grad_clip)
            if not torch.isfinite(norm):
                skipped += 1
                continue
            self.policy_opt.step()
            first = float(objective.detach()) if it == 0 else first
            last = float(objective.detach())
        kept = incumbent is not None and self._keep_better(incumbent, start_cont, start_classes, prior)
        return {
            "policy_kept_incumbent": float(kept),
            "policy_objective_first": first,
            "policy_objective_last": last,
            "policy_skipped_steps": float(skipped),
            "cholesky_jitter_retries": float(stats.jitter_retries),
            "cholesky_failures": float(stats.cholesky_failures),
        }

    def _policy_snapshot(self) -> dict[str, torch.Tensor]:
        return {k: v.detach().clone() for k, v in self.policy.state_dict().items()}

    def _keep_better(
        self,
        incumbent: dict[str, torch.Tensor],
        start_cont: torch.Tensor,
        start_classes: torch.Tensor,
        prior: NoveltyPrior | None,
    ) -> bool:
        """Score the new policy and ``incumbent`` on the same fresh noise; load the incumbent if it scores higher.

        A fresh policy is one local optimum of a noisy objective: now and then it is worse than the one that
        earned the last episode's reward, and this guards against it.
        """
        p = self.params
        action_noise = self.n_actions if p.relaxation == "gumbel" else None
        noise = draw_common_noise(
            start_cont, start_classes, self.model, p.particles, self.settings.horizon, action_noise, self.generator
        )

        def score() -> float:
            with torch.no_grad():
                return float(
                    expected_return(
                        self.model, self.policy, self.scaler, self.task.reward_fn, noise, self.settings, None, prior
                    )
                )

        new_score, new_state = score(), self._policy_snapshot()
        self.policy.load_state_dict(incumbent)
        if score() > new_score:
            return True
        self.policy.load_state_dict(new_state)
        return False

    def _new_policy(self) -> Policy:
        """A fresh policy, initialised from the agent's torch generator (not the global RNG)."""
        n_in, n_out, discrete, low, high = self._policy_shape
        seed = int(torch.randint(2**62, (1,), generator=self.generator))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return Policy(
                n_in,
                n_out,
                self.params.policy_hidden,
                discrete,
                low,
                high,
                self.params.logit_bound,
                self.params.policy_input_gain,
            )

    def _novelty_prior(self) -> NoveltyPrior | None:
        if self.params.novelty_lengthscale <= 0 or not self.task.classes:
            return None
        visited = np.concatenate([np.concatenate([ep["obs"][:1], ep["next_obs"]]) for ep in self.episodes])
        scaled = self.scaler(torch.as_tensor(self.task.split(visited)[0]))
        return NoveltyPrior(
            torch.unique(torch.round(scaled, decimals=3), dim=0), self.params.novelty_lengthscale, self._class_prior()
        )

    def _class_prior(self) -> list[torch.Tensor]:
        """The task's prior, moved linearly from ``optimistic_prior`` to ``class_prior`` over the decay episodes."""
        decay = self.params.novelty_decay_episodes
        weight = max(0.0, 1.0 - self.learn_steps / decay) if decay > 0 else 0.0
        pairs = zip(self.task.optimistic_prior or [], self.task.class_prior or [], strict=True)
        return [torch.as_tensor(weight * start + (1.0 - weight) * final, dtype=torch.float32) for start, final in pairs]

    # --- data ---

    def _training_batch(self) -> TransitionBatch:
        episodes = self.episodes[-self.params.data_episodes :] if self.params.data_episodes else self.episodes
        obs = np.concatenate([ep["obs"] for ep in episodes])
        next_obs = np.concatenate([ep["next_obs"] for ep in episodes])
        actions = np.concatenate([ep["actions"] for ep in episodes])
        cont, classes = (torch.as_tensor(a) for a in self.task.split(obs))
        next_cont, next_classes = (torch.as_tensor(a) for a in self.task.split(next_obs))
        if not bool(self.scaler.ready):
            self.scaler.set(cont.mean(0), cont.std(0, correction=0).clamp(min=1e-3))
        probs = one_hot_classes(classes, self.task.classes) if self.params.categorical_inputs else []
        inputs = model_inputs(self.scaler(cont), probs, self._action_encoding(actions))
        return TransitionBatch(inputs, next_cont - cont, next_classes, self.scaler(next_cont))

    def _action_encoding(self, actions: np.ndarray) -> torch.Tensor:
        if self.task.discrete:
            return torch.nn.functional.one_hot(torch.as_tensor(actions, dtype=torch.int64), self.n_actions).float()
        return self.policy.scaled_action(torch.as_tensor(actions, dtype=torch.float32).reshape(len(actions), -1))

    def _policy_input(self, obs: np.ndarray) -> torch.Tensor:
        cont, classes = (torch.as_tensor(a).unsqueeze(0) for a in self.task.split(obs))
        probs = one_hot_classes(classes, self.task.classes) if self.params.categorical_inputs else []
        return policy_inputs(self.scaler(cont), probs)

    def _init_scaler_from_bounds(self) -> None:
        space = self.task.observation_space
        low, high = space.low[self.task.continuous_dims], space.high[self.task.continuous_dims]
        if np.all(np.isfinite(low)) and np.all(np.isfinite(high)):
            self.scaler.set(torch.as_tensor((low + high) / 2.0), torch.as_tensor((high - low) / 2.0))

    @staticmethod
    def _episode_arrays(steps: list[tuple[np.ndarray, Any, float, np.ndarray]]) -> dict[str, np.ndarray]:
        obs, actions, rewards, next_obs = zip(*steps, strict=True)
        return {
            "obs": np.stack(obs),
            "actions": np.asarray(actions),
            "rewards": np.asarray(rewards, dtype=np.float32),
            "next_obs": np.stack(next_obs),
        }


def make_agent(params: PilcoParams, env: gym.Env, seed: int, *, task: Any = None) -> PilcoAgent:
    """Deep PILCO for ``env``; ArenaEnv's task (reward P(N_E = n)) is built automatically.

    Other environments: build a :class:`PilcoTask` and call ``PilcoAgent(params, task, seed)``.
    """
    if not is_arena_env(env):
        raise TypeError(
            f"make_agent knows the reward of ArenaEnv only; for {env} build a PilcoTask and use PilcoAgent directly"
        )
    task = arena_task(env, params.observation_dims, params.novelty_optimism, params.novelty_optimism_start)
    return PilcoAgent(params, task, seed)
