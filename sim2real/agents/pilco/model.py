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


def _mlp(sizes: list[int]) -> nn.ModuleList:
    return nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(sizes))


def _hidden(layers: nn.ModuleList, h: torch.Tensor, masks: list[torch.Tensor] | None) -> torch.Tensor:
    for i, layer in enumerate(layers):
        h = F.relu(layer(h))
        if masks is not None:
            h = h * masks[i]
    return h


class DropoutDynamics(nn.Module):
    """ReLU MLPs with dropout on every hidden layer: a Gaussian delta head and categorical heads.

    ``class_input`` says what the categorical heads read. ``"transition"``: the transition net's features of
    (state, action), as in plain Deep PILCO. ``"next_state"``: a second dropout net (widths ``class_hidden``,
    default ``hidden``) of the scaled *next* continuous state, an observation model. It is right where a
    categorical dim is a function of the continuous state (the arena's N_E depends only on where the robot is, as
    the enemies do not move), and a count seen on arrival from one side is then predicted for staying too.

    ``delta_mean`` / ``delta_std`` (buffers) map the network's normalised delta to state units; they are refitted
    to the data set before every model fit.
    """

    def __init__(
        self,
        n_inputs: int,
        n_continuous: int,
        classes: list[int],
        hidden: list[int],
        dropout: float,
        class_input: str = "transition",
        class_hidden: list[int] | None = None,
    ):
        super().__init__()
        self.hidden_layers = _mlp([n_inputs, *hidden])
        self.delta_head = nn.Linear(hidden[-1], n_continuous)
        self.observes_state = class_input == "next_state" and bool(classes)
        obs_hidden = list(class_hidden or hidden)
        self.class_layers = _mlp([n_continuous, *obs_hidden]) if self.observes_state else nn.ModuleList()
        self.class_head = nn.Linear(obs_hidden[-1] if self.observes_state else hidden[-1], max(1, sum(classes)))
        self.log_noise_std = nn.Parameter(torch.full((n_continuous,), math.log(0.1)))
        self.classes = list(classes)
        self.dropout = float(dropout)
        self.register_buffer("delta_mean", torch.zeros(n_continuous))
        self.register_buffer("delta_std", torch.ones(n_continuous))

    @property
    def hidden_sizes(self) -> list[int]:
        """Widths of every masked layer: the transition net's, then the observation net's (if any)."""
        return [layer.out_features for layer in [*self.hidden_layers, *self.class_layers]]

    def draw_masks(self, n_rows: int, generator: torch.Generator) -> list[torch.Tensor]:
        """One dropout mask per row and hidden layer, scaled by 1 / (1 - p) (inverted dropout)."""
        keep = 1.0 - self.dropout
        return [torch.bernoulli(torch.full((n_rows, h), keep), generator=generator) / keep for h in self.hidden_sizes]

    def forward(
        self, inputs: torch.Tensor, masks: list[torch.Tensor] | None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Normalised delta mean (N, n_continuous) and class logits (N, sum(classes)), or None for the logits
        when they come from the next state (:meth:`observe`); ``masks`` None = no dropout."""
        h = _hidden(self.hidden_layers, inputs, masks)
        return self.delta_head(h), None if self.observes_state else self.class_head(h)

    def observe(self, scaled_state: torch.Tensor, masks: list[torch.Tensor] | None) -> torch.Tensor:
        """Class logits (N, sum(classes)) of scaled continuous states (N, n_continuous): the observation net."""
        own = None if masks is None else masks[len(self.hidden_layers) :]
        return self.class_head(_hidden(self.class_layers, scaled_state, own))

    def split_logits(self, logits: torch.Tensor) -> list[torch.Tensor]:
        """The concatenated logits as one tensor per categorical dimension."""
        return list(torch.split(logits, self.classes, dim=-1)) if self.classes else []

    def noise_var(self, min_std: float) -> torch.Tensor:
        """Aleatoric variance of the continuous state change, state units squared (n_continuous,)."""
        std = torch.clamp(self.log_noise_std.exp(), min=min_std) * self.delta_std
        return std**2


@dataclass
class TransitionBatch:
    """Model training data: inputs (N, n_inputs), continuous deltas (N, Dc), next classes (N, n_categorical),
    and the scaled next continuous states (N, Dc) that the observation net reads (``class_input=next_state``)."""

    inputs: torch.Tensor
    deltas: torch.Tensor
    next_classes: torch.Tensor
    next_states: torch.Tensor | None = None

    def rows(self, index: torch.Tensor) -> TransitionBatch:
        pick = None if self.next_states is None else self.next_states[index]
        return TransitionBatch(self.inputs[index], self.deltas[index], self.next_classes[index], pick)


def model_loss(
    model: DropoutDynamics, batch: TransitionBatch, masks: list[torch.Tensor], min_std: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(total, Gaussian NLL of the normalised deltas, summed cross-entropy of the categorical heads)."""
    mean, logits = model(batch.inputs, masks)
    if logits is None:
        if batch.next_states is None:
            raise ValueError("this model's class heads read the next state: the batch needs next_states")
        logits = model.observe(batch.next_states, masks)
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
        batch = data.rows(index)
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
