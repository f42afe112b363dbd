"""The policy: a small tanh MLP from the scaled state to a distribution over discrete moves, or to a box action."""

from __future__ import annotations

import itertools

import torch
from torch import nn


class StateScaler(nn.Module):
    """Affine map of the continuous state to roughly [-1, 1]: (s - centre) / scale; fixed once set."""

    def __init__(self, n_continuous: int):
        super().__init__()
        self.register_buffer("centre", torch.zeros(n_continuous))
        self.register_buffer("scale", torch.ones(n_continuous))
        self.register_buffer("ready", torch.zeros((), dtype=torch.bool))

    def set(self, centre: torch.Tensor, scale: torch.Tensor) -> None:
        self.centre.copy_(centre)
        self.scale.copy_(scale.clamp(min=1e-6))
        self.ready.fill_(True)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return (state - self.centre) / self.scale


class Policy(nn.Module):
    """pi(state): action probabilities (..., n_actions) for discrete actions, else a box action (..., dim).

    ``action_low`` / ``action_high`` bound box actions through tanh; they are unused for discrete actions.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        hidden: list[int],
        discrete: bool,
        action_low: torch.Tensor | None = None,
        action_high: torch.Tensor | None = None,
        logit_bound: float | None = None,
        input_gain: float = 1.0,
    ):
        super().__init__()
        layers: list[nn.Module] = []
        sizes = [n_inputs, *hidden]
        for a, b in itertools.pairwise(sizes):
            layers += [nn.Linear(a, b), nn.Tanh()]
        last = nn.Linear(sizes[-1], n_outputs)
        with torch.no_grad():  # start close to uniform (discrete) or the box centre
            last.weight.mul_(0.1)
            last.bias.zero_()
        self.net = nn.Sequential(*layers, last)
        self.discrete = discrete
        self.logit_bound = logit_bound
        self.input_gain = float(input_gain)
        low = action_low if action_low is not None else -torch.ones(n_outputs)
        high = action_high if action_high is not None else torch.ones(n_outputs)
        self.register_buffer("action_low", low.float())
        self.register_buffer("action_high", high.float())

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        out = self.net(inputs * self.input_gain)
        if self.discrete:
            if self.logit_bound is not None:
                out = self.logit_bound * torch.tanh(out / self.logit_bound)
            return torch.softmax(out, dim=-1)
        return self.action_low + 0.5 * (torch.tanh(out) + 1.0) * (self.action_high - self.action_low)

    def scaled_action(self, action: torch.Tensor) -> torch.Tensor:
        """A box action mapped to [-1, 1] (the model's action input)."""
        return 2.0 * (action - self.action_low) / (self.action_high - self.action_low) - 1.0
