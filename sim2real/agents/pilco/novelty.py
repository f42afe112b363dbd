"""A GP-like epistemic prior for the categorical heads, over a fixed-size store of visited states.

An MC-dropout network extrapolates its class probabilities confidently to states it has never seen (a GP reverts
to its prior there, which is what makes PILCO explore). With the similarity k(s) = max_i exp(-|s - s_i|^2 / 2 l^2)
of a scaled predicted state s to the visited scaled states s_i, the class probabilities the reward sees are
k p_model + (1 - k) q, with q the task's prior class distribution (an optimistic q, mass on the rewarding class,
explores like R-max).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

#: store rows beyond the visited states: this far away (in lengthscales) they add exp(-FAR^2 / 2) = 0
FAR = 1.0e4


@dataclass(frozen=True)
class VisitedStore:
    """Visited states in units of the lengthscale, padded to a fixed ``capacity`` rows (fixed shapes: no
    recompiles). Exact (every distinct state) while they fit; beyond that they are snapped to a grid of
    ``resolution`` (scaled units; 0 = exact), doubled from l / 8 until they fit."""

    points: torch.Tensor  # (capacity, Dc), scaled state / lengthscale; padding rows at FAR
    squared_norms: torch.Tensor  # (capacity,)
    count: int
    resolution: float


def visited_store(scaled: torch.Tensor, capacity: int, lengthscale: float) -> VisitedStore:
    """Build the store from visited scaled states (N, Dc)."""
    points, resolution = torch.unique(scaled, dim=0), 0.0
    if points.shape[0] > capacity:
        resolution = lengthscale / 8.0
        while (points := torch.unique(torch.round(scaled / resolution) * resolution, dim=0)).shape[0] > capacity:
            resolution *= 2.0
    store = torch.full((capacity, scaled.shape[1]), FAR)
    store[: points.shape[0]] = points / lengthscale
    return VisitedStore(store, (store * store).sum(-1), int(points.shape[0]), resolution)


@dataclass(frozen=True)
class NoveltyPrior:
    """The blend of model class probabilities with a prior away from visited states, on raw (state-unit) inputs.

    ``centre`` / ``inv_scale``: the state scaler (s - centre) / scale folded with the lengthscale,
    inv_scale = 1 / (scale l); ``class_prior``: q per categorical dim (C_j,).
    """

    store: VisitedStore
    centre: torch.Tensor  # (Dc,)
    inv_scale: torch.Tensor  # (Dc,)
    class_prior: list[torch.Tensor]

    def similarity(self, state: torch.Tensor) -> torch.Tensor:
        """k (...,) in [0, 1] for raw states (..., Dc)."""
        u = ((state - self.centre) * self.inv_scale).reshape(-1, state.shape[-1])
        sq = (u * u).sum(-1, keepdim=True) + self.store.squared_norms - 2.0 * (u @ self.store.points.T)
        return torch.exp(-0.5 * sq.min(-1).values.clamp(min=0.0)).view(state.shape[:-1])

    def blend(self, state: torch.Tensor, probs: list[torch.Tensor]) -> list[torch.Tensor]:
        """Class probabilities [(..., C_j)] of raw next states (..., Dc), moved towards the prior away from data."""
        k = self.similarity(state).unsqueeze(-1)
        return [q + k * (p - q) for p, q in zip(probs, self.class_prior, strict=True)]


def novelty_prior(
    visited_scaled: torch.Tensor,
    *,
    centre: torch.Tensor,
    scale: torch.Tensor,
    lengthscale: float,
    capacity: int,
    class_prior: list[torch.Tensor],
) -> NoveltyPrior:
    """The prior over visited scaled states (N, Dc), for a scaler with ``centre`` and ``scale`` (Dc,)."""
    store = visited_store(visited_scaled, capacity, lengthscale)
    return NoveltyPrior(store, centre.clone(), 1.0 / (scale * lengthscale), class_prior)
