"""The dynamics model: an MC-dropout Bayesian neural network over normalised inputs and outputs.

Inputs: the scaled continuous state, optionally the categorical state as one-hot / probabilities, and the action
(one-hot for discrete actions, scaled to [-1, 1] for boxes). Outputs: the normalised change of the continuous state
(Gaussian, learned homoscedastic noise) and one logit vector per categorical state dimension of the *next* state.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F


class DropoutDynamics(nn.Module):
    """ReLU MLP with dropout on every hidden layer, a Gaussian delta head and categorical heads.

    ``delta_mean`` / ``delta_std`` (buffers) map the network's normalised delta to state units; they are refitted
    to the data set before every model fit.
    """

    def __init__(self, n_inputs: int, n_continuous: int, classes: list[int], hidden: list[int], dropout: float):
        super().__init__()
        sizes = [n_inputs, *hidden]
        self.hidden_layers = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(sizes))
        self.delta_head = nn.Linear(sizes[-1], n_continuous)
        self.class_head = nn.Linear(sizes[-1], max(1, sum(classes)))
        self.log_noise_std = nn.Parameter(torch.full((n_continuous,), math.log(0.1)))
        self.classes = list(classes)
        self.dropout = float(dropout)
        self.register_buffer("delta_mean", torch.zeros(n_continuous))
        self.register_buffer("delta_std", torch.ones(n_continuous))

    @property
    def hidden_sizes(self) -> list[int]:
        return [layer.out_features for layer in self.hidden_layers]

    def draw_masks(self, n_rows: int, generator: torch.Generator) -> list[torch.Tensor]:
        """One dropout mask per row and hidden layer, scaled by 1 / (1 - p) (inverted dropout)."""
        keep = 1.0 - self.dropout
        return [torch.bernoulli(torch.full((n_rows, h), keep), generator=generator) / keep for h in self.hidden_sizes]

    def forward(self, inputs: torch.Tensor, masks: list[torch.Tensor] | None) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised delta mean (N, n_continuous) and class logits (N, sum(classes)); ``masks`` None = no dropout."""
        h = inputs
        for i, layer in enumerate(self.hidden_layers):
            h = F.relu(layer(h))
            if masks is not None:
                h = h * masks[i]
        return self.delta_head(h), self.class_head(h)

    def split_logits(self, logits: torch.Tensor) -> list[torch.Tensor]:
        """The concatenated logits as one tensor per categorical dimension."""
        return list(torch.split(logits, self.classes, dim=-1)) if self.classes else []

    def noise_var(self, min_std: float) -> torch.Tensor:
        """Aleatoric variance of the continuous state change, state units squared (n_continuous,)."""
        std = torch.clamp(self.log_noise_std.exp(), min=min_std) * self.delta_std
        return std**2


@dataclass
class TransitionBatch:
    """Model training data: inputs (N, n_inputs), continuous deltas (N, Dc), next classes (N, n_categorical)."""

    inputs: torch.Tensor
    deltas: torch.Tensor
    next_classes: torch.Tensor


def model_loss(
    model: DropoutDynamics, batch: TransitionBatch, masks: list[torch.Tensor], min_std: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(total, Gaussian NLL of the normalised deltas, summed cross-entropy of the categorical heads)."""
    mean, logits = model(batch.inputs, masks)
    target = (batch.deltas - model.delta_mean) / model.delta_std
    log_std = torch.clamp(model.log_noise_std, min=math.log(min_std))
    nll = (0.5 * ((target - mean) / log_std.exp()) ** 2 + log_std).sum(-1).mean()
    ce = torch.zeros(())
    for j, part in enumerate(model.split_logits(logits)):
        ce = ce + F.cross_entropy(part, batch.next_classes[:, j])
    return nll + ce, nll, ce


def fit_model(
    model: DropoutDynamics,
    optimiser: torch.optim.Optimizer,
    data: TransitionBatch,
    iterations: int,
    batch_size: int,
    min_std: float,
    generator: torch.Generator,
) -> dict[str, float]:
    """Refit the output normaliser, then run ``iterations`` Adam steps on random minibatches (warm start).

    A step whose loss is not finite is skipped; if the parameters end non-finite they are restored to their
    values before the fit. Returns diagnostics: final loss parts and the number of skipped steps.
    """
    backup = {k: v.detach().clone() for k, v in model.state_dict().items()}
    with torch.no_grad():
        model.delta_mean.copy_(data.deltas.mean(0))
        model.delta_std.copy_(data.deltas.std(0, correction=0).clamp(min=1e-2) if len(data.deltas) > 1 else 1.0)
    n = data.inputs.shape[0]
    skipped, nll, ce = 0, float("nan"), float("nan")
    model.train()
    for _ in range(iterations):
        index = torch.randint(n, (min(batch_size, n),), generator=generator)
        batch = TransitionBatch(data.inputs[index], data.deltas[index], data.next_classes[index])
        loss, nll_t, ce_t = model_loss(model, batch, model.draw_masks(len(index), generator), min_std)
        if not torch.isfinite(loss):
            skipped += 1
            continue
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        nll, ce = float(nll_t.detach()), float(ce_t.detach())
    restored = not all(torch.isfinite(p).all() for p in model.parameters())
    if restored:
        model.load_state_dict(backup)
    return {"model_nll": nll, "model_ce": ce, "model_skipped_steps": float(skipped), "model_restored": float(restored)}
