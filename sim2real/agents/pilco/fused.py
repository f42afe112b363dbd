"""Moment matching as one autograd node with a hand-written backward pass (eager only), full or diagonal.

Eagerly, a rollout step is a hundred or more tiny tensor operations, and at the sizes of a policy search (tens of
particles, a few state dims) their dispatch and autograd bookkeeping cost more than their arithmetic. The
moment-matching block was the largest of them: mean, covariance, a jitter ladder of batched Cholesky tries, the
factor with its backward. :func:`moment_match_resample` computes the same (to float rounding) with a fraction of
the operations: it tries the first jitter alone and walks the ladder only when that fails, and writes out the
backward pass (the Cholesky one as ``torch.linalg.cholesky``'s own). The compiled rollout traces the plain tensor
code of :mod:`sim2real.agents.pilco.rollout` instead, which inductor fuses.
"""

from __future__ import annotations

from typing import Any

import torch
from torch.autograd.function import once_differentiable


class _Resample(torch.autograd.Function):
    """mean + L z_k, differentiable in (states, weights) through mean, covariance and factor (computed outside)."""

    @staticmethod
    def forward(
        ctx: Any,
        states: torch.Tensor,
        weights: torch.Tensor,
        mean: torch.Tensor,
        diff: torch.Tensor,
        factor: torch.Tensor,
        z: torch.Tensor,
        diagonal_only: torch.Tensor | None,
    ) -> torch.Tensor:
        z = z.expand(factor.shape[0], *z.shape)
        ctx.save_for_backward(weights, mean, diff, factor, z, diagonal_only)
        return torch.baddbmm(mean, z, factor.transpose(1, 2))

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        weights, mean, diff, factor, z, diagonal_only = ctx.saved_tensors
        w = weights.unsqueeze(1)  # (P, 1, N)
        g_cov = _cholesky_backward(factor, torch.bmm(grad.transpose(1, 2), z))
        if diagonal_only is not None:  # the fallback diag(max(cov_ii, 0)) + jitter depends on the diagonal only
            g_cov = torch.where(diagonal_only.view(-1, 1, 1), torch.diag_embed(torch.diagonal(g_cov, 0, -2, -1)), g_cov)
        # cov = sum_n w_n d_n d_n^T: d cov / d d_n gives w_n 2 G d_n (G = g_cov, symmetric); here without w_n
        g_diff = 2.0 * torch.bmm(diff, g_cov)  # (P, N, D)
        g_mean = grad.sum(1, keepdim=True) - torch.bmm(w, g_diff)  # d_n = x_n - mean
        g_states = weights.unsqueeze(-1) * (g_diff + g_mean)  # mean = sum_n w_n x_n
        g_weights = None
        if ctx.needs_input_grad[1]:  # d_n^T G d_n + x_n^T g_mean, with x_n = d_n + mean
            g_weights = (diff * (0.5 * g_diff + g_mean)).sum(-1) + (mean * g_mean).sum(-1)
        return g_states, g_weights, None, None, None, None, None


def _cholesky_backward(factor: torch.Tensor, grad: torch.Tensor) -> torch.Tensor:
    """d loss / d A (P, D, D), symmetric, for A = L L^T with L = ``factor`` and d loss / d L = ``grad`` (as
    ``torch.linalg.cholesky``'s own backward computes it)."""
    upper = factor.transpose(-2, -1)
    phi = torch.bmm(upper, grad).tril()
    phi = 0.5 * (phi + phi.tril(-1).transpose(-2, -1))
    phi = torch.linalg.solve_triangular(upper, phi, upper=True, left=True)
    return torch.linalg.solve_triangular(factor, phi, upper=False, left=False)


def moment_match_resample(
    states: torch.Tensor,
    weights: torch.Tensor,
    base: torch.Tensor,
    z: torch.Tensor,
    ladder: tuple[float, ...],
) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
    """K particles (P, K, D) mean + L z_k from weighted next states ``states`` (P, N, D), ``weights`` (P, N)
    (summing to 1 per policy): the weighted mean, covariance + ``base`` (D, D: the noise's diagonal) and its
    Cholesky factor L with the first jitter of ``ladder`` that works (as
    :func:`~sim2real.agents.pilco.rollout.cholesky_factor` chooses it). Returns (particles, retries (P,), failed
    (P,)), the last two None when the first jitter worked for every policy."""
    from sim2real.agents.pilco.rollout import cholesky_factor

    w = weights.detach().unsqueeze(1)  # detached: no graph is recorded here (cheaper than a no_grad block)
    mean = torch.bmm(w, states.detach())  # (P, 1, D)
    diff = states.detach() - mean
    cov = torch.baddbmm(base, diff.transpose(1, 2) * w, diff)
    factor, info = torch.linalg.cholesky_ex(cov + ladder[0] * torch.eye(cov.shape[-1]))
    retries = failed = None
    if bool(info.any()):  # rare: the whole ladder, as the branch-free version walks it
        with torch.no_grad():
            factor, retries, failed = cholesky_factor(cov, ladder)
    diagonal_only = failed if failed is not None and bool(failed.any()) else None
    particles = _Resample.apply(states, weights, mean, diff, factor, z, diagonal_only)
    return particles, retries, failed


class _DiagonalResample(torch.autograd.Function):
    """mean + std * z_k with a diagonal covariance, differentiable in (states, weights)."""

    @staticmethod
    def forward(
        ctx: Any, states: torch.Tensor, weights: torch.Tensor, base: torch.Tensor, z: torch.Tensor
    ) -> torch.Tensor:
        w = weights.unsqueeze(1)  # (P, 1, N)
        mean = torch.bmm(w, states)  # (P, 1, D)
        diff = states - mean
        std = torch.sqrt(torch.bmm(w, diff * diff) + base)
        ctx.save_for_backward(weights, mean, diff, std, z)
        return torch.addcmul(mean, z, std)

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        weights, mean, diff, std, z = ctx.saved_tensors
        g_mean = grad.sum(1, keepdim=True)  # (P, 1, D)
        g_var = (grad * z).sum(1, keepdim=True) / (2.0 * std)
        # var = sum_n w_n d_n^2 with sum_n w_n d_n = 0: the mean's own path into var contributes nothing
        g_states = weights.unsqueeze(-1) * torch.addcmul(g_mean, diff, g_var, value=2.0)
        g_weights = None
        if ctx.needs_input_grad[1]:
            g_weights = (diff * (diff * g_var + g_mean)).sum(-1) + (mean * g_mean).sum(-1)
        return g_states, g_weights, None, None


def diagonal_resample(states: torch.Tensor, weights: torch.Tensor, base: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """K particles (P, K, D) mean + std * z_k from weighted next states ``states`` (P, N, D), ``weights`` (P, N)
    (summing to 1 per policy): the weighted mean and variance per dim, ``base`` (D,: the noise's variance and the
    jitter) added to the variance; ``z`` (K, D) standard-normal draws."""
    return _DiagonalResample.apply(states, weights, base, z)
