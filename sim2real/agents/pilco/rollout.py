"""Particle evaluation of a policy on the learned model (Deep PILCO), batched over particles x actions.

Each of K particles keeps one dropout mask (one sampled network) for the whole rollout. At each step every
particle branches over the actions (discrete, ``expectation``: exact expectation with weights pi(a | s)) or takes
one relaxed action (``gumbel``, straight-through, with pre-drawn noise) or a box action; the weighted next states
are moment-matched to one Gaussian (full covariance via Cholesky, or diagonal) and K new particles are drawn from it
with pre-drawn standard-normal noise (common random numbers). The expected reward of a step is the weighted mean
over particles (and actions) of ``reward_fn`` on the predicted next state; for the arena that is P(N_E = n).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch.nn import functional as F

from sim2real.agents.pilco.model import DropoutDynamics
from sim2real.agents.pilco.policy import Policy, StateScaler

#: reward_fn(next_state (K, B, Dc) in state units, class_probs [(K, B, C_j)]) -> expected reward (K, B)
RewardFn = Callable[[torch.Tensor, list[torch.Tensor]], torch.Tensor]


@dataclass
class CommonNoise:
    """Randomness shared by ``crn_steps`` optimiser steps: start particles, dropout masks, resampling noise."""

    start_states: torch.Tensor  # (K, Dc), state units
    start_classes: torch.Tensor  # (K, n_categorical), long
    masks: list[torch.Tensor]  # per hidden layer (K, h)
    resample: torch.Tensor  # (H, K, Dc), standardised over K
    gumbel: torch.Tensor | None  # (H, K, A) Gumbel(0, 1) noise, relaxation = gumbel only


@dataclass
class RolloutSettings:
    horizon: int
    discount: float
    moment_matching: bool
    covariance: str  # full | diag
    jitter: float
    max_jitter_tries: int
    relaxation: str  # expectation | gumbel
    temperature: float
    min_noise_std: float
    categorical_inputs: bool


@dataclass
class NoveltyPrior:
    """GP-like epistemic correction of the categorical heads away from the data.

    An MC-dropout network extrapolates its class probabilities confidently to states it has never seen (a GP
    reverts to its prior there, which is what makes PILCO explore). With similarity
    k(s) = max_i exp(-|s - s_i|^2 / (2 l^2)) of a scaled predicted state s to the visited scaled states s_i, the
    class probabilities used by the reward are k p_model + (1 - k) q, with q the task's prior class distribution
    (uniform unless given; an optimistic q, mass on the rewarding class, explores like R-max).
    """

    visited: torch.Tensor  # (N, Dc) scaled visited states
    lengthscale: float  # l, scaled state units
    class_prior: list[torch.Tensor]  # q per categorical dim (C_j,)

    def similarity(self, scaled: torch.Tensor) -> torch.Tensor:
        """k (...,) in [0, 1] for scaled states (..., Dc)."""
        flat = scaled.reshape(-1, scaled.shape[-1])
        sq = torch.cdist(flat, self.visited).pow(2).min(-1).values
        return torch.exp(-0.5 * sq / self.lengthscale**2).view(scaled.shape[:-1])

    def blend(self, scaled: torch.Tensor, probs: list[torch.Tensor]) -> list[torch.Tensor]:
        k = self.similarity(scaled).unsqueeze(-1)
        return [k * p + (1.0 - k) * q for p, q in zip(probs, self.class_prior, strict=True)]


@dataclass
class RolloutStats:
    """Counters of numerical trouble during one rollout."""

    jitter_retries: int = 0
    cholesky_failures: int = 0


def draw_common_noise(
    starts: torch.Tensor,
    start_classes: torch.Tensor,
    model: DropoutDynamics,
    n_particles: int,
    horizon: int,
    n_actions: int | None,
    generator: torch.Generator,
) -> CommonNoise:
    """Draw K start particles from the observed start states and fresh masks and noise."""
    pick = torch.randint(starts.shape[0], (n_particles,), generator=generator)
    z = torch.randn((horizon, n_particles, starts.shape[1]), generator=generator)
    z = (z - z.mean(1, keepdim=True)) / z.std(1, keepdim=True).clamp(min=1e-6)
    gumbel = None
    if n_actions is not None:
        u = torch.rand((horizon, n_particles, n_actions), generator=generator).clamp(1e-10, 1 - 1e-10)
        gumbel = -torch.log(-torch.log(u))
    return CommonNoise(starts[pick], start_classes[pick], model.draw_masks(n_particles, generator), z, gumbel)


def one_hot_classes(classes: torch.Tensor, sizes: list[int]) -> list[torch.Tensor]:
    """Integer classes (N, n_categorical) as one-hot float tensors [(N, C_j)]."""
    return [F.one_hot(classes[:, j], c).float() for j, c in enumerate(sizes)]


def model_inputs(scaled_state: torch.Tensor, class_probs: list[torch.Tensor], action: torch.Tensor) -> torch.Tensor:
    """The model's input row: scaled continuous state, class probabilities (may be empty), action encoding."""
    return torch.cat([scaled_state, *class_probs, action], dim=-1)


def policy_inputs(scaled_state: torch.Tensor, class_probs: list[torch.Tensor]) -> torch.Tensor:
    return torch.cat([scaled_state, *class_probs], dim=-1) if class_probs else scaled_state


def _branch(
    policy: Policy, scaled: torch.Tensor, probs_in: list[torch.Tensor], noise_t: torch.Tensor | None, cfg
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per particle: action encodings (K, B, A_enc) and weights (K, B) summing to 1 over all K x B."""
    k = scaled.shape[0]
    out = policy(policy_inputs(scaled, probs_in))
    if not policy.discrete:
        return policy.scaled_action(out).unsqueeze(1), torch.full((k, 1), 1.0 / k)
    n_actions = out.shape[-1]
    if cfg.relaxation == "expectation":
        actions = torch.eye(n_actions).expand(k, n_actions, n_actions)
        return actions, out / k
    soft = torch.softmax((torch.log(out.clamp(min=1e-12)) + noise_t) / cfg.temperature, dim=-1)
    hard = F.one_hot(soft.argmax(-1), n_actions).float()
    return (hard + soft - soft.detach()).unsqueeze(1), torch.full((k, 1), 1.0 / k)


def _moment_match(
    next_state: torch.Tensor, weights: torch.Tensor, noise_var: torch.Tensor, z: torch.Tensor, cfg, stats: RolloutStats
) -> torch.Tensor:
    """K new particles (K, Dc) from the Gaussian fitted to the weighted next states (K, B, Dc)."""
    if not cfg.moment_matching:  # per-particle Gaussian of its own action mixture, diagonal
        w = weights / weights.sum(1, keepdim=True)
        mean = (w.unsqueeze(-1) * next_state).sum(1)
        var = (w.unsqueeze(-1) * (next_state - mean.unsqueeze(1)) ** 2).sum(1) + noise_var
        return mean + z * torch.sqrt(var + cfg.jitter)
    w = weights.reshape(1, -1)  # (1, K B); plain matmuls, einsum's parsing is a measurable share of a rollout
    flat = next_state.reshape(w.shape[1], -1)  # (K B, Dc)
    mean = (w @ flat)[0]
    diff = flat - mean
    if cfg.covariance == "diag":
        var = (w @ diff**2)[0] + noise_var
        return mean + z * torch.sqrt(var + cfg.jitter)
    cov = (diff.T * w) @ diff + torch.diag(noise_var)
    eye = torch.eye(cov.shape[0])
    jitter = cfg.jitter
    for attempt in range(cfg.max_jitter_tries + 1):
        chol, info = torch.linalg.cholesky_ex(cov + jitter * eye)
        if int(info) == 0:
            return mean + z @ chol.T
        stats.jitter_retries += int(attempt < cfg.max_jitter_tries)
        jitter = max(jitter, 1e-8) * 10.0
    stats.cholesky_failures += 1  # fall back to the diagonal
    var = torch.diagonal(cov).clamp(min=0.0) + jitter
    return mean + z * torch.sqrt(var)


def expected_return(
    model: DropoutDynamics,
    policy: Policy,
    scaler: StateScaler,
    reward_fn: RewardFn,
    noise: CommonNoise,
    cfg: RolloutSettings,
    stats: RolloutStats | None = None,
    prior: NoveltyPrior | None = None,
) -> torch.Tensor:
    """J: the discounted sum over the horizon of the expected per-step reward (a scalar, differentiable)."""
    stats = stats if stats is not None else RolloutStats()
    state = noise.start_states
    sizes = model.classes
    class_probs = one_hot_classes(noise.start_classes, sizes)
    noise_var = model.noise_var(cfg.min_noise_std)
    total = torch.zeros(())
    branches = 1 if (cfg.relaxation == "gumbel" or not policy.discrete) else policy.net[-1].out_features
    masks = [m.repeat_interleave(branches, 0) for m in noise.masks]
    for t in range(cfg.horizon):
        scaled = scaler(state)
        probs_in = class_probs if cfg.categorical_inputs else []
        gumbel_t = noise.gumbel[t] if noise.gumbel is not None else None
        actions, weights = _branch(policy, scaled, probs_in, gumbel_t, cfg)
        k, b = weights.shape
        flat = model_inputs(
            scaled.repeat_interleave(b, 0),
            [p.repeat_interleave(b, 0) for p in probs_in],
            actions.reshape(k * b, -1),
        )
        delta_n, logits = model(flat, masks)
        next_state = state.unsqueeze(1) + (delta_n * model.delta_std + model.delta_mean).view(k, b, -1)
        if logits is None:  # the categorical heads read the predicted next state
            logits = model.observe(scaler(next_state).reshape(k * b, -1), masks)
        next_probs = [torch.softmax(part, -1).view(k, b, -1) for part in model.split_logits(logits)]
        if prior is not None:
            next_probs = prior.blend(scaler(next_state), next_probs)
        total = total + cfg.discount**t * (weights * reward_fn(next_state, next_probs)).sum()
        if cfg.categorical_inputs:
            w_row = weights / weights.sum(1, keepdim=True)
            class_probs = [(w_row.unsqueeze(-1) * p).sum(1) for p in next_probs]
        state = _moment_match(next_state, weights, noise_var, noise.resample[t], cfg, stats)
    return total
