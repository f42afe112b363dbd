"""Particle evaluation of a population of policies on the frozen learned model (Deep PILCO).

Each of K particles keeps one dropout mask (one sampled network) for the whole rollout. At each step every
particle branches over the actions (discrete, ``expectation``: exact expectation with weights pi(a | s)) or takes
one relaxed action (``gumbel``, straight-through, with pre-drawn noise) or a box action; the weighted next states
are moment-matched to one Gaussian (full covariance via Cholesky, or diagonal) and K new particles are drawn from it
with pre-drawn standard-normal noise (common random numbers). The expected reward of a step is the weighted mean
over particles (and actions) of the task's reward; with a termination function it is weighted by the probability
that the episode is still running.

Shapes: P policies (a CMA-ES population; 1 for gradient search) x K particles x B branches (the discrete actions
with ``expectation``, else 1) x Dc continuous state dims. The noise and the model are shared by the whole
population (common random numbers), so candidates are compared on the same draws. Everything here is branch-free
tensor code (the Cholesky retry included), so :mod:`torch.compile` sees one graph per step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch.nn import functional as F

from sim2real.agents.pilco.fused import diagonal_resample, moment_match_resample
from sim2real.agents.pilco.model import DropoutDynamics, FrozenDynamics, apply_change
from sim2real.agents.pilco.novelty import NoveltyPrior
from sim2real.agents.pilco.policy import Layer, PolicyHead, fold_input, layers_forward, population_layers
from sim2real.envs.task_model import FeasibleFn, RewardFn, TerminationFn


@dataclass
class CommonNoise:
    """Randomness shared by ``crn_steps`` optimiser steps: start particles, dropout masks, resampling noise."""

    start_states: torch.Tensor  # (K, Dc), state units
    start_classes: torch.Tensor  # (K, n_categorical), long
    masks: list[torch.Tensor]  # per hidden layer (K, h)
    resample: torch.Tensor  # (H, K, Dc), standardised over K
    gumbel: torch.Tensor | None  # (H, K, A) Gumbel(0, 1) noise, relaxation = gumbel only


@dataclass(frozen=True)
class RolloutSettings:
    """The static part of a rollout (Python values: one compiled graph per distinct settings).

    ``jitter_ladder``: the diagonal jitter of each Cholesky try, then the jitter of the diagonal fallback.
    """

    horizon: int
    discount: float
    moment_matching: bool
    covariance: str  # full | diag
    jitter_ladder: tuple[float, ...]
    relaxation: str  # expectation | gumbel
    temperature: float
    categorical_inputs: bool


def jitter_ladder(jitter: float, max_tries: int) -> tuple[float, ...]:
    """Jitter of try 0 .. max_tries (each failure multiplies it by 10, from at least 1e-8), then the fallback's."""
    ladder = [jitter]
    for _ in range(max_tries + 1):
        ladder.append(max(ladder[-1], 1e-8) * 10.0)
    return tuple(ladder)


@dataclass(frozen=True)
class RolloutProblem:
    """What one policy search evaluates: the frozen model, the task's functions, the policy's input map.

    ``feasible``: where the system can be (None: anywhere); a predicted move that ends elsewhere stays put.
    ``policy_centre`` / ``policy_gain``: the policy reads (x - centre) * gain of its raw input x (the continuous
    state, then the class probabilities when ``categorical_inputs``); ``head`` turns its outputs into actions.
    """

    model: FrozenDynamics
    reward: RewardFn
    termination: TerminationFn | None
    prior: NoveltyPrior | None
    head: PolicyHead
    policy_centre: torch.Tensor
    policy_gain: torch.Tensor
    settings: RolloutSettings
    feasible: FeasibleFn | None = None


@dataclass
class RolloutResult:
    """J per policy (P,) and counters of numerical trouble (tensors, summed over steps and policies)."""

    objective: torch.Tensor
    jitter_retries: torch.Tensor
    cholesky_failures: torch.Tensor


def draw_common_noise(
    starts: torch.Tensor,
    start_classes: torch.Tensor,
    *,
    model: DropoutDynamics,
    horizon: int,
    n_actions: int | None,
    generator: torch.Generator,
) -> CommonNoise:
    """Common random numbers for K start particles (K, Dc) / classes (K, n_categorical): masks and noise."""
    n_particles = starts.shape[0]
    z = torch.randn((horizon, n_particles, starts.shape[1]), generator=generator)
    z = (z - z.mean(1, keepdim=True)) / z.std(1, keepdim=True).clamp(min=1e-6)
    gumbel = None
    if n_actions is not None:
        u = torch.rand((horizon, n_particles, n_actions), generator=generator).clamp(1e-10, 1 - 1e-10)
        gumbel = -torch.log(-torch.log(u))
    return CommonNoise(starts, start_classes, model.draw_masks(n_particles, generator), z, gumbel)


def one_hot_classes(classes: torch.Tensor, sizes: list[int]) -> list[torch.Tensor]:
    """Integer classes (N, n_categorical) as one-hot float tensors [(N, C_j)]."""
    return [F.one_hot(classes[:, j], c).float() for j, c in enumerate(sizes)]


def model_inputs(scaled_state: torch.Tensor, class_probs: list[torch.Tensor], action: torch.Tensor) -> torch.Tensor:
    """The model's input row: scaled continuous state, class probabilities (may be empty), action encoding."""
    return torch.cat([scaled_state, *class_probs, action], dim=-1)


def policy_inputs(scaled_state: torch.Tensor, class_probs: list[torch.Tensor]) -> torch.Tensor:
    return torch.cat([scaled_state, *class_probs], dim=-1) if class_probs else scaled_state


#: the largest state dimension whose Cholesky factor the compiled rollout writes out element by element
UNROLLED_CHOLESKY_MAX_DIM = 8


def unrolled_cholesky(a: torch.Tensor, floor: float | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Cholesky factors (..., D, D) of matrices (..., D, D) written out as elementwise tensor code (small D),
    and whether each matrix was positive definite (...,). Compiled, it fuses into one kernel and its backward
    into another, where ``linalg.cholesky_ex`` and its backward are a dozen library calls per step.
    ``floor``: clamp the pivots to it before the square root (for tries whose factor is thrown away)."""
    d = a.shape[-1]
    rows: list[list[torch.Tensor]] = [[] for _ in range(d)]
    positive = torch.ones(a.shape[:-2], dtype=torch.bool)
    for j in range(d):
        pivot = a[..., j, j] - sum((rows[j][k] ** 2 for k in range(j)), torch.zeros(()))
        positive = positive & (pivot > 0)
        diag = torch.sqrt(pivot if floor is None else pivot.clamp(min=floor))
        rows[j].append(diag)
        for i in range(j + 1, d):
            dot = sum((rows[i][k] * rows[j][k] for k in range(j)), torch.zeros(()))
            rows[i].append((a[..., i, j] - dot) / diag)
    zero = torch.zeros_like(a[..., 0, 0])
    factor = torch.stack([torch.stack(row + [zero] * (d - len(row)), -1) for row in rows], -2)
    return factor, positive


def _cholesky(a: torch.Tensor, floor: float | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(factor, positive definite): elementwise when compiling small matrices, else ``linalg.cholesky_ex``."""
    if torch.compiler.is_compiling() and a.shape[-1] <= UNROLLED_CHOLESKY_MAX_DIM:
        return unrolled_cholesky(a, floor)
    factor, info = torch.linalg.cholesky_ex(a)
    return factor, info == 0


def cholesky_factor(cov: torch.Tensor, ladder: tuple[float, ...]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Lower Cholesky factors (P, D, D) of cov + jitter I with the first jitter of ``ladder`` that works, branch-free.

    The tries run batched without gradients; the chosen matrix (or, where every try failed, the diagonal
    diag(max(cov_ii, 0)) + last jitter) is factorised once more with gradients. Returns (factors, retries (P,),
    failed (P,)): retries = failed tries before the one used, failed = no try worked (the diagonal was used).
    """
    tries = torch.tensor(ladder[:-1], dtype=cov.dtype)
    eye = torch.eye(cov.shape[-1], dtype=cov.dtype)
    with torch.no_grad():
        ok = _cholesky(cov.detach().unsqueeze(1) + tries.view(1, -1, 1, 1) * eye, floor=1e-30)[1]  # (P, tries)
        worked = ok.any(1)
        first = torch.argmax(ok.to(torch.int8), 1)
        retries = torch.where(worked, first, len(ladder) - 2)
        chosen = tries[first].view(-1, 1, 1)
    fallback = torch.diag_embed(torch.diagonal(cov, dim1=-2, dim2=-1).clamp(min=0.0) + ladder[-1])
    matrix = torch.where(worked.view(-1, 1, 1), cov + chosen * eye, fallback)
    return _cholesky(matrix)[0], retries, ~worked


def _branch(
    problem: RolloutProblem, layers: list[Layer], state: torch.Tensor, class_in: list[torch.Tensor], gumbel_t
) -> tuple[torch.Tensor | None, torch.Tensor, torch.Tensor]:
    """(first-layer action term (P|1, K|1, B, h), action rows for the reward (P, K, B, A), weights (P, K, B)).

    Weights sum to 1 over K x B per policy. The term is None for a box action of one policy, eagerly: the
    transition multiplies the raw action itself (:func:`_transition_rows`).
    """
    cfg, model = problem.settings, problem.model
    inputs = torch.cat([state, *class_in], dim=-1) if class_in else state
    out = layers_forward(layers, inputs, problem.head)  # (P, K, A): probabilities or box actions
    p, k, n = out.shape
    if not problem.head.discrete:  # a box action, raw units (the model's encoding is folded into action_w)
        box = out.unsqueeze(2)
        term = None if p == 1 and not torch.compiler.is_compiling() else F.linear(box, model.action_w)
        return term, box, torch.full((1, 1, 1), 1.0 / k)
    if cfg.relaxation == "expectation":
        eye = torch.eye(n).expand(p, k, n, n)
        return model.action_w.view(1, 1, n, -1), eye, out / k
    soft = torch.softmax((torch.log(out.clamp(min=1e-12)) + gumbel_t) / cfg.temperature, dim=-1)
    relaxed = F.one_hot(soft.argmax(-1), n).float() + soft - soft.detach()
    return F.linear(relaxed, model.action_w.T).unsqueeze(2), relaxed.unsqueeze(2), torch.full((1, 1, 1), 1.0 / k)


def _masked_relu(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """relu(x) * mask. Compiled, it is written x * where(x > 0, mask, 0) so that the backward keeps one float
    multiplier: inductor's saved bool masks of relu made the compiled training step 2x slower (measured)."""
    if torch.compiler.is_compiling():
        return x * torch.where(x > 0, mask, 0.0)
    return F.relu(x) * mask


def _transition(
    model: FrozenDynamics,
    state: torch.Tensor,
    class_in: list[torch.Tensor],
    action_term: torch.Tensor | None,
    masks,
    *,
    box_actions: torch.Tensor | None = None,
    feasible: FeasibleFn | None = None,
    class_heads: bool = True,
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Next states (P, K, B, Dc) and class probabilities [(P, K, B, C_j)] of one sampled network per particle.

    ``action_term``: the first layer's action term (:func:`_branch`), or None with ``box_actions`` (1, K, 1, A),
    raw. An angle of ``model.angle_pairs`` is turned by its predicted change. With ``feasible``, a next state
    that cannot occur is replaced by the state the move started from (the observation net then reads that one).
    ``class_heads`` False: no class probabilities (an empty list)."""
    n_hidden = len(model.hidden)
    one_row = state.shape[0] == 1 and (action_term is None or action_term.shape[1:3] == (state.shape[1], 1))
    if one_row and not torch.compiler.is_compiling():  # P = 1, one branch
        next_state, h = _transition_rows(model, state, class_in, action_term, masks[: 1 + n_hidden], box_actions)
    else:
        if action_term is None:
            raise ValueError("a batched transition needs the first layer's action term")
        first = F.linear(state, model.state_w, model.first_b)
        if model.class_w is not None:
            first = first + F.linear(torch.cat(class_in, -1), model.class_w)
        h = _masked_relu(first.unsqueeze(2) + action_term, masks[0])
        for (weight, bias), mask in zip(model.hidden, masks[1 : 1 + n_hidden], strict=True):
            h = _masked_relu(F.linear(h, weight, bias), mask)
        next_state = apply_change(state.unsqueeze(2), F.linear(h, model.delta_w, model.delta_b), model.angle_pairs)
    if feasible is not None:
        keep = feasible(next_state).clamp(0.0, 1.0).unsqueeze(-1)
        next_state = state.unsqueeze(2) + keep * (next_state - state.unsqueeze(2))
    if not model.classes or not class_heads:
        return next_state, []
    if model.class_from_transition:
        features = h
    else:
        features = next_state
        for (weight, bias), mask in zip(model.observe, masks[1 + n_hidden :], strict=True):
            features = _masked_relu(F.linear(features, weight, bias), mask)
    logits = F.linear(features, model.class_w_out, model.class_b)
    return next_state, [torch.softmax(part, -1) for part in torch.split(logits, model.classes, dim=-1)]


def _transition_rows(
    model: FrozenDynamics,
    state: torch.Tensor,
    class_in: list[torch.Tensor],
    action_term: torch.Tensor | None,
    masks: list[torch.Tensor],
    box_actions: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The transition network for one policy and one branch (P = 1, B = 1), eagerly: the same products on the K
    particles as rows of 2-D matrices (fewer operations than the batched form); the first layer's action term, or
    with ``action_term`` None the raw ``box_actions`` (1, K, 1, A) times their weights. Returns the next states
    (1, K, 1, Dc) and the last hidden features (1, K, 1, h)."""
    k = state.shape[1]
    rows = state.view(k, -1)
    t = model.transposed()
    pre = torch.addmm(model.first_b, rows, t["state"])
    if model.class_w is not None:
        pre = torch.addmm(pre, torch.cat(class_in, -1).view(k, -1), t["class"])
    if action_term is None:
        if box_actions is None:
            raise ValueError("the transition needs the action term or the raw box actions")
        pre = torch.addmm(pre, box_actions.view(k, -1), t["action"])
    else:
        pre = pre + action_term.view(k, -1)
    h = F.relu(pre) * masks[0].view(k, -1)
    for i, ((_, bias), mask) in enumerate(zip(model.hidden, masks[1:], strict=True)):
        h = F.relu(torch.addmm(bias, h, t[f"hidden{i}"])) * mask.view(k, -1)
    next_rows = apply_change(rows, torch.addmm(model.delta_b, h, t["delta"]), model.angle_pairs)
    return next_rows.view(1, k, 1, -1), h.view(1, k, 1, -1)


def _resample(
    cfg: RolloutSettings, model: FrozenDynamics, next_state: torch.Tensor, weights: torch.Tensor, z: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
    """K new particles (P, K, Dc) from the weighted next states (P, K, B, Dc); (particles, retries, failures).

    The counters are None where nothing can fail (no Cholesky factor) or, eagerly, where the first jitter worked
    for every policy. Compiled, the tiny products are elementwise sums (they fuse) and the counters are tensors
    (one graph whatever happens); eagerly, moment matching is one autograd node (full:
    :func:`~sim2real.agents.pilco.fused.moment_match_resample`; diagonal:
    :func:`~sim2real.agents.pilco.fused.diagonal_resample`)."""
    noise_var = model.noise_var
    p, k, b, d = next_state.shape
    if not cfg.moment_matching:  # per-particle Gaussian of its own action mixture, diagonal
        if b == 1:
            return next_state[:, :, 0] + z * torch.sqrt(noise_var + cfg.jitter_ladder[0]), None, None
        w = weights / weights.sum(2, keepdim=True).clamp(min=1e-12)  # a terminated particle has weight 0
        mean = (w.unsqueeze(-1) * next_state).sum(2)
        var = (w.unsqueeze(-1) * (next_state - mean.unsqueeze(2)) ** 2).sum(2) + noise_var
        return mean + z * torch.sqrt(var + cfg.jitter_ladder[0]), None, None
    w = weights.expand(p, k, b).reshape(p, 1, k * b)
    flat = next_state.reshape(p, k * b, d)
    if not torch.compiler.is_compiling():
        if cfg.covariance == "full":
            return moment_match_resample(flat, w.view(p, k * b), model.noise_diag(), z, cfg.jitter_ladder)
        return diagonal_resample(flat, w.view(p, k * b), noise_var + cfg.jitter_ladder[0], z), None, None
    mean = (w.transpose(1, 2) * flat).sum(1, keepdim=True)  # (P, 1, Dc)
    diff = flat - mean
    weighted = diff * w.transpose(1, 2)
    if cfg.covariance == "diag":
        var = (weighted * diff).sum(1, keepdim=True) + noise_var
        return mean + z * torch.sqrt(var + cfg.jitter_ladder[0]), None, None
    cov = (weighted.unsqueeze(-1) * diff.unsqueeze(-2)).sum(1) + torch.diag(noise_var)
    factor, retries, failed = cholesky_factor(cov, cfg.jitter_ladder)
    return mean + (z.view(1, k, 1, d) * factor.unsqueeze(1)).sum(-1), retries, failed


@dataclass
class StepCarry:
    """What one rollout step hands to the next: particles (P, K, Dc), class inputs [(P, K, C_j)] (only with
    ``categorical_inputs``), survival (P, K, 1) (only with a termination), J so far and trouble counters (P,)."""

    state: torch.Tensor
    class_in: list[torch.Tensor]
    alive: torch.Tensor | None
    total: torch.Tensor
    retries: torch.Tensor
    failures: torch.Tensor


def rollout_step(
    problem: RolloutProblem,
    layers: list[Layer],
    masks: list[torch.Tensor],
    carry: StepCarry,
    z_t: torch.Tensor,
    gumbel_t: torch.Tensor | None,
    discount_t: torch.Tensor,
) -> StepCarry:
    """One step for every policy and particle: act, predict, score, moment-match and resample.

    ``layers``: the folded policy population (:func:`~sim2real.agents.pilco.policy.population_layers`); ``masks``:
    [(1, K, 1, h)]; ``z_t``: (K, Dc) resampling noise;
    ``discount_t``: the 0-d discount of this step (a tensor, so one compiled graph serves every step).
    """
    cfg, model = problem.settings, problem.model
    state, class_in, alive = carry.state, carry.class_in, carry.alive
    action_term, actions, weights = _branch(problem, layers, state, class_in, gumbel_t)
    prior = problem.prior
    kernel = prior is not None and prior.kernel_classes  # the observed classes replace the class heads
    next_state, probs = _transition(
        model,
        state,
        class_in,
        action_term,
        masks,
        box_actions=None if problem.head.discrete else actions,
        feasible=problem.feasible,
        class_heads=not kernel,
    )
    if prior is not None:
        probs = prior.blend(next_state, probs)
    now = state.unsqueeze(2).expand_as(next_state)
    reward = problem.reward(now, actions, next_state, probs)
    if problem.termination is not None and alive is not None:
        p, k = state.shape[:2]
        weights = weights * alive
        total = carry.total + discount_t * (weights * reward).sum((1, 2))
        weights = weights * (1.0 - problem.termination(now, actions, next_state, probs).clamp(0.0, 1.0))
        alive = weights.sum(2, keepdim=True) * k  # per particle (no moment matching) ...
        if cfg.moment_matching:  # ... or the survival of the whole matched Gaussian
            alive = (alive.sum(1, keepdim=True) / k).expand(p, k, 1).contiguous()
        weights = weights / weights.sum((1, 2), keepdim=True).clamp(min=1e-12)
    else:
        total = carry.total + discount_t * (weights * reward).sum((1, 2))
    if cfg.categorical_inputs:
        w_row = weights / weights.sum(2, keepdim=True).clamp(min=1e-12)
        class_in = [(w_row.unsqueeze(-1) * q).sum(2) for q in probs]
    state, tried, failed = _resample(cfg, model, next_state, weights, z_t)
    if tried is None or failed is None:  # eager, and the first jitter worked: nothing to count
        return StepCarry(state, class_in, alive, total, carry.retries, carry.failures)
    return StepCarry(state, class_in, alive, total, carry.retries + tried, carry.failures + failed)


def rollout_segment(
    problem: RolloutProblem,
    layers: list[Layer],
    masks: list[torch.Tensor],
    carry: StepCarry,
    z: torch.Tensor,
    gumbel: torch.Tensor | None,
    discounts: torch.Tensor,
) -> StepCarry:
    """S consecutive steps (S = len(discounts)): ``z`` (S, K, Dc), ``gumbel`` (S, K, A) or None, ``discounts`` (S,).

    The unit that :mod:`sim2real.agents.pilco.compiled` compiles: one graph per segment length, so a long
    horizon is a few calls of one graph (its compile time does not grow with the horizon).
    """
    gumbels = gumbel.unbind(0) if gumbel is not None else [None] * discounts.shape[0]
    for z_t, gumbel_t, discount_t in zip(z.unbind(0), gumbels, discounts.unbind(0), strict=True):
        carry = rollout_step(problem, layers, masks, carry, z_t, gumbel_t, discount_t)
    return carry


#: a segment function: :func:`rollout_segment` itself, or a compiled version of it
SegmentFn = Callable[..., StepCarry]


#: the most rollout steps in one compiled segment
MAX_SEGMENT_STEPS = 2


def segment_length(horizon: int, longest: int | None = None) -> int:
    """The largest divisor of ``horizon`` up to ``longest`` (default :data:`MAX_SEGMENT_STEPS`): the steps of one
    compiled segment."""
    most = MAX_SEGMENT_STEPS if longest is None else longest
    return max(d for d in range(1, min(horizon, most) + 1) if horizon % d == 0)


def expected_return(
    problem: RolloutProblem,
    params: list[torch.Tensor],
    noise: CommonNoise,
    *,
    segment: SegmentFn = rollout_segment,
    steps_per_segment: int | None = None,
) -> RolloutResult:
    """J per policy: the discounted sum over the horizon of the expected per-step reward, (P,), differentiable.

    ``params``: the policy population (:func:`~sim2real.agents.pilco.policy.policy_forward`), P = its leading dim;
    the horizon runs as segments of ``steps_per_segment`` steps (default: all in one).
    """
    cfg, model = problem.settings, problem.model
    features = problem.head.features
    layers = population_layers(fold_input(params, problem.policy_centre, problem.policy_gain, features), features)
    p, k = params[0].shape[0], noise.start_states.shape[0]
    state = noise.start_states.unsqueeze(0).expand(p, *noise.start_states.shape).contiguous()
    class_in = []
    if cfg.categorical_inputs:
        starts = one_hot_classes(noise.start_classes, model.classes)
        class_in = [c.unsqueeze(0).expand(p, *c.shape).contiguous() for c in starts]
    alive = torch.ones(p, k, 1) if problem.termination is not None else None
    total = torch.zeros(p)
    if segment is not rollout_segment and torch.is_grad_enabled():
        # the carry of every later segment depends on the policy: the first one's inputs require gradients too, so
        # that one compiled graph (not a second one for the first segment) serves every segment
        state, total = state.clone().requires_grad_(), total.requires_grad_()
        alive = alive.requires_grad_() if alive is not None else None
        class_in = [c.clone().requires_grad_() for c in class_in]
    counters = [torch.zeros(p, dtype=torch.long) for _ in range(2)]  # distinct tensors: aliasing would recompile
    carry = StepCarry(state, class_in, alive, total, *counters)
    masks = [m.view(1, k, 1, -1) for m in noise.masks]
    discounts = cfg.discount ** torch.arange(cfg.horizon, dtype=torch.float32)
    length = steps_per_segment or cfg.horizon
    for t in range(0, cfg.horizon, length):
        gumbel = noise.gumbel[t : t + length] if noise.gumbel is not None else None
        carry = segment(
            problem, layers, masks, carry, noise.resample[t : t + length], gumbel, discounts[t : t + length]
        )
    return RolloutResult(carry.total, carry.retries.sum(), carry.failures.sum())
