"""The policy: a small tanh MLP from the scaled state to a distribution over discrete moves, or to a box action.

One implementation serves acting, gradient search and CMA-ES: :func:`policy_forward` evaluates a *population*
of P parameter sets at once (weights with a leading P dim); the :class:`Policy` module is the population of one.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import torch
from torch import nn


class StateScaler(nn.Module):
    """Affine map of the continuous state to roughly [-1, 1]: (s - centre) / scale; fixed once set."""

    centre: torch.Tensor  #: (Dc,) raw state units
    scale: torch.Tensor  #: (Dc,) raw state units per scaled unit
    ready: torch.Tensor  #: () bool: set from data or bounds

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


@dataclass(frozen=True)
class PolicyHead:
    """How the last layer's outputs become actions: probabilities (discrete) or a bounded box action.

    ``low`` / ``high``: (Da,) box bounds (unused for discrete actions); ``logit_bound``: logits = b tanh(raw / b).
    A box action is centre + half_range tanh(raw), with centre = (low + high) / 2 and half_range = (high - low) / 2.
    """

    discrete: bool
    low: torch.Tensor
    high: torch.Tensor
    logit_bound: float | None
    centre: torch.Tensor = field(init=False, repr=False)
    half_range: torch.Tensor = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", 0.5 * (self.low + self.high))
        object.__setattr__(self, "half_range", 0.5 * (self.high - self.low))

    def __call__(self, out: torch.Tensor) -> torch.Tensor:
        if self.discrete:
            if self.logit_bound is not None:
                out = self.logit_bound * torch.tanh(out / self.logit_bound)
            return torch.softmax(out, dim=-1)
        return torch.addcmul(self.centre, self.half_range, torch.tanh(out))


#: one layer of a policy population, as the batched product wants it: weight (P, in, out), bias (P, 1, out)
Layer = tuple[torch.Tensor, torch.Tensor]


def population_layers(params: list[torch.Tensor]) -> list[Layer]:
    """``params`` (weights (P, out, in) and biases (P, out), alternating) as :data:`Layer` s, once per rollout
    rather than once per step."""
    return [(params[i].transpose(1, 2), params[i + 1].unsqueeze(1)) for i in range(0, len(params), 2)]


def population_linear(h: torch.Tensor, layer: Layer) -> torch.Tensor:
    """h (P|1, N, in) -> (P, N, out) for a population of layers (:data:`Layer`)."""
    weight, bias = layer
    if h.shape[0] != weight.shape[0]:
        h = h.expand(weight.shape[0], *h.shape[1:])
    return torch.baddbmm(bias, h, weight)


def layers_forward(layers: list[Layer], inputs: torch.Tensor, head: PolicyHead) -> torch.Tensor:
    """Outputs (P, N, A) of a population of tanh MLPs (:func:`population_layers`) on inputs (P|1, N, in)."""
    h = inputs
    for i, layer in enumerate(layers):
        h = population_linear(h, layer)
        if i < len(layers) - 1:
            h = torch.tanh(h)
    return head(h)


def policy_forward(params: list[torch.Tensor], inputs: torch.Tensor, head: PolicyHead) -> torch.Tensor:
    """Outputs (P, N, A) of a population of MLPs on inputs (P, N, in) (or (1, N, in), shared by all P).

    ``params`` alternate weights (P, out, in) and biases (P, out), layer by layer; hidden layers are tanh.
    """
    return layers_forward(population_layers(params), inputs, head)


def fold_input(params: list[torch.Tensor], centre: torch.Tensor, gain: torch.Tensor) -> list[torch.Tensor]:
    """The same population acting on raw inputs x instead of (x - centre) * gain: first layer folded."""
    weight = params[0] * gain
    bias = params[1] - (weight * centre).sum(-1)
    return [weight, bias, *params[2:]]


class Policy(nn.Module):
    """pi(state): action probabilities (..., n_actions) for discrete actions, else a box action (..., dim).

    ``action_low`` / ``action_high`` bound box actions through tanh; they are unused for discrete actions.
    Inputs are the scaled state (and class probabilities), multiplied by ``input_gain`` before the first layer.
    """

    action_low: torch.Tensor  #: (Da,) env units
    action_high: torch.Tensor  #: (Da,) env units

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        *,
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

    @property
    def head(self) -> PolicyHead:
        return PolicyHead(self.discrete, self.action_low, self.action_high, self.logit_bound)

    @property
    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def population(self) -> list[torch.Tensor]:
        """This policy's parameters as a population of one (views, gradients flow to the module)."""
        return [p.unsqueeze(0) for p in self.parameters()]

    def unflatten(self, flat: torch.Tensor) -> list[torch.Tensor]:
        """A population (P, n_parameters) of flat parameter vectors as :func:`policy_forward` params."""
        shapes = [p.shape for p in self.parameters()]
        parts = torch.split(flat, [math.prod(s) for s in shapes], dim=1)
        return [part.reshape(flat.shape[0], *shape) for part, shape in zip(parts, shapes, strict=True)]

    def flat(self) -> torch.Tensor:
        """The parameters as one vector (n_parameters,)."""
        return torch.nn.utils.parameters_to_vector(self.parameters()).detach()

    def load_flat(self, flat: torch.Tensor) -> None:
        torch.nn.utils.vector_to_parameters(flat.to(torch.float32), self.parameters())

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """Inputs (N, n_inputs) -> probabilities or box actions (N, n_outputs)."""
        return policy_forward(self.population(), (inputs * self.input_gain).unsqueeze(0), self.head)[0]

    def scaled_action(self, action: torch.Tensor) -> torch.Tensor:
        """A box action mapped to [-1, 1] (the model's action input)."""
        return 2.0 * (action - self.action_low) / (self.action_high - self.action_low) - 1.0
