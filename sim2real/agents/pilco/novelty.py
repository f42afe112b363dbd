"""A GP-like epistemic prior for the categorical heads, over a fixed-size store of visited states.

An MC-dropout network extrapolates its class probabilities confidently to states it has never seen (a GP reverts
to its prior there, which is what makes PILCO explore). With the similarity k(s) = max_i exp(-|s - s_i|^2 / 2 l^2)
of a scaled predicted state s to the visited scaled states s_i, the class probabilities the reward sees are
k p_model + (1 - k) q, with q the task's prior class distribution (an optimistic q, mass on the rewarding class,
explores like R-max).

With observed classes in the store (``class_estimate: kernel``), p_model is replaced by their kernel-weighted
frequencies (Nadaraya-Watson with the same lengthscale, each observation weighted by its age): a class seen at a
place is predicted there however few times it was seen and whatever its neighbours showed, as a GP's posterior
mean would; the network's class heads smooth over neighbouring cells and under-predict a class seen once.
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
    ``resolution`` (scaled units; 0 = exact), doubled from l / 8 until they fit. ``class_counts``: per
    categorical dim, how often each class was observed at each row (capacity, C_j); None if not recorded."""

    points: torch.Tensor  # (capacity, Dc), scaled state / lengthscale; padding rows at FAR
    squared_norms: torch.Tensor  # (capacity,)
    count: int
    resolution: float
    class_counts: list[torch.Tensor] | None = None


def visited_store(
    scaled: torch.Tensor,
    capacity: int,
    lengthscale: float,
    *,
    classes: torch.Tensor | None = None,
    class_sizes: list[int] | None = None,
    class_weights: torch.Tensor | None = None,
) -> VisitedStore:
    """Build the store from visited scaled states (N, Dc), with their observed classes (N, n_categorical) long
    and the class counts ``class_sizes`` when given; ``class_weights`` (N,): what each observation counts
    (default 1)."""
    points, inverse = torch.unique(scaled, dim=0, return_inverse=True)
    resolution = 0.0
    if points.shape[0] > capacity:
        resolution = lengthscale / 8.0
        while True:
            snapped = torch.round(scaled / resolution) * resolution
            points, inverse = torch.unique(snapped, dim=0, return_inverse=True)
            if points.shape[0] <= capacity:
                break
            resolution *= 2.0
    store = torch.full((capacity, scaled.shape[1]), FAR)
    store[: points.shape[0]] = points / lengthscale
    counts = None
    if classes is not None and class_sizes is not None:
        counts = []
        weights = torch.ones(len(inverse)) if class_weights is None else class_weights.float()
        for j, size in enumerate(class_sizes):
            table = torch.zeros(capacity, size)
            table.index_put_((inverse, classes[:, j]), weights, accumulate=True)
            counts.append(table)
    return VisitedStore(store, (store * store).sum(-1), int(points.shape[0]), resolution, counts)


@dataclass(frozen=True)
class NoveltyPrior:
    """The blend of model class probabilities with a prior away from visited states, on raw (state-unit) inputs.

    ``centre`` / ``inv_scale``: the state scaler (s - centre) / scale folded with the lengthscale,
    inv_scale = 1 / (scale l); ``class_prior``: q per categorical dim (C_j,); ``kernel_classes``: the store's
    observed classes stand in for the model's class probabilities.
    """

    store: VisitedStore
    centre: torch.Tensor  # (Dc,)
    inv_scale: torch.Tensor  # (Dc,)
    class_prior: list[torch.Tensor]
    kernel_classes: bool = False

    def _scaled(self, state: torch.Tensor) -> torch.Tensor:
        return ((state - self.centre) * self.inv_scale).reshape(-1, state.shape[-1])

    def similarity(self, state: torch.Tensor) -> torch.Tensor:
        """k (...,) in [0, 1] for raw states (..., Dc)."""
        nearest = _squared_distances(self._scaled(state), self.store).min(-1).values
        return torch.exp(-0.5 * nearest).view(state.shape[:-1])

    def observed_classes(self, state: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """(k (...,), [(..., C_j)]): the similarity and the kernel-weighted class frequencies of the visited
        states near raw states (..., Dc) (Nadaraya-Watson; uniform where no visited state is near)."""
        if self.store.class_counts is None:
            raise ValueError("this prior's store holds no observed classes")
        weights = torch.exp(-0.5 * _squared_distances(self._scaled(state), self.store))  # (N, capacity)
        k = weights.max(-1).values.view(state.shape[:-1])
        estimates = []
        for counts in self.store.class_counts:
            mass = weights @ counts  # (N, C_j)
            total = mass.sum(-1, keepdim=True)
            uniform = torch.full_like(mass, 1.0 / counts.shape[1])
            estimate = torch.where(total > 1e-12, mass / total.clamp(min=1e-12), uniform)
            estimates.append(estimate.view(*state.shape[:-1], counts.shape[1]))
        return k, estimates

    def blend(self, next_state: torch.Tensor, probs: list[torch.Tensor]) -> list[torch.Tensor]:
        """Class probabilities [(..., C_j)] of raw next states (..., Dc), moved towards the prior away from data.

        ``probs``: the model's [(..., C_j)]; ignored (may be empty) with ``kernel_classes``."""
        if self.kernel_classes:
            k, probs = self.observed_classes(next_state)
        else:
            k = self.similarity(next_state)
        k = k.unsqueeze(-1)
        return [q + k * (p - q) for p, q in zip(probs, self.class_prior, strict=True)]


def _squared_distances(u: torch.Tensor, store: VisitedStore) -> torch.Tensor:
    """|u - u_i|^2 (N, capacity) to the store rows u_i, for rows u (N, Dc) in lengthscale units."""
    sq = (u * u).sum(-1, keepdim=True) + store.squared_norms - 2.0 * (u @ store.points.T)
    return sq.clamp(min=0.0)


def novelty_prior(
    visited_scaled: torch.Tensor,
    *,
    centre: torch.Tensor,
    scale: torch.Tensor,
    lengthscale: float,
    capacity: int,
    class_prior: list[torch.Tensor],
    visited_classes: torch.Tensor | None = None,
    class_sizes: list[int] | None = None,
    class_weights: torch.Tensor | None = None,
) -> NoveltyPrior:
    """The prior over visited scaled states (N, Dc), for a scaler with ``centre`` and ``scale`` (Dc,).

    ``visited_classes``: the classes observed at those states (N, n_categorical) long, with ``class_sizes``
    (C_j each): the prior then predicts them near the data (``kernel_classes``).
    """
    store = visited_store(
        visited_scaled,
        capacity,
        lengthscale,
        classes=visited_classes,
        class_sizes=class_sizes,
        class_weights=class_weights,
    )
    return NoveltyPrior(store, centre.clone(), 1.0 / (scale * lengthscale), class_prior, store.class_counts is not None)
