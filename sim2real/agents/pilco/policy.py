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
    A box action is centre + half_range squash(raw), with centre = (low + high) / 2, half_range = (high - low) / 2
    and ``squash`` tanh or sin (PILCO's: periodic, so a policy pushed to a bound keeps a gradient there, where
    tanh's vanishes). ``features``: what the layers before the outputs are (``mlp`` or ``rbf``,
    :func:`population_layers`).
    """

    discrete: bool
    low: torch.Tensor
    high: torch.Tensor
    logit_bound: float | None
    features: str = "mlp"
    squash: str = "tanh"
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
        squashed = torch.sin(out) if self.squash == "sin" else torch.tanh(out)
        return torch.addcmul(self.centre, self.half_range, squashed)


#: one layer of a policy population, as the batched product wants it: weight (P, in, out), bias (P, 1, out)
Layer = tuple[torch.Tensor, torch.Tensor]


def population_layers(params: list[torch.Tensor], features: str = "mlp") -> list[Layer]:
    """``params`` as :data:`Layer` s, once per rollout rather than once per step. ``mlp``: weights (P, out, in) and
    biases (P, out), alternating. ``rbf``: centres (P, M, in), log inverse lengthscales (P, in), then the output
    layer's weight (P, out, M) and bias (P, out); the bases become one linear layer of [h, h^2] (:func:`radial_basis`).
    """
    if features == "rbf":
        centres, log_gain, weight, bias = params
        gain2 = (2.0 * log_gain).exp().unsqueeze(1)  # (P, 1, in): inverse squared lengthscales
        # -|g (h - c)|^2 / 2 = sum_i g_i^2 c_i h_i - g_i^2 h_i^2 / 2 - g_i^2 c_i^2 / 2: linear in [h, h^2]
        linear = torch.cat([gain2 * centres, (-0.5 * gain2).expand_as(centres)], -1).transpose(1, 2)  # (P, 2in, M)
        offset = (-0.5 * gain2 * centres.pow(2)).sum(-1).unsqueeze(1)  # (P, 1, M)
        return [(linear, offset), (weight.transpose(1, 2), bias.unsqueeze(1))]
    return [(params[i].transpose(1, 2), params[i + 1].unsqueeze(1)) for i in range(0, len(params), 2)]


def radial_basis(h: torch.Tensor, layer: Layer) -> torch.Tensor:
    """exp(-|(h - c_m) / l|^2 / 2) (P, N, M) of inputs h (P|1, N, in) for bases c (P, M, in) with lengthscales l
    (per input), computed as exp of a linear layer of [h, h^2] (``layer`` from :func:`population_layers`): a few
    operations per call where the differences to every centre would be a (P, N, M, in) tensor."""
    return torch.exp(population_linear(torch.cat([h, h * h], -1), layer))


def population_linear(h: torch.Tensor, layer: Layer) -> torch.Tensor:
    """h (P|1, N, in) -> (P, N, out) for a population of layers (:data:`Layer`)."""
    weight, bias = layer
    if h.shape[0] != weight.shape[0]:
        h = h.expand(weight.shape[0], *h.shape[1:])
    return torch.baddbmm(bias, h, weight)


def layers_forward(layers: list[Layer], inputs: torch.Tensor, head: PolicyHead) -> torch.Tensor:
    """Outputs (P, N, A) of a population of tanh MLPs or radial basis networks (:func:`population_layers`) on
    inputs (P|1, N, in)."""
    h = inputs
    if head.features == "rbf":
        return head(population_linear(radial_basis(h, layers[0]), layers[1]))
    for i, layer in enumerate(layers):
        h = population_linear(h, layer)
        if i < len(layers) - 1:
            h = torch.tanh(h)
    return head(h)


def policy_forward(params: list[torch.Tensor], inputs: torch.Tensor, head: PolicyHead) -> torch.Tensor:
    """Outputs (P, N, A) of a population of MLPs on inputs (P, N, in) (or (1, N, in), shared by all P).

    ``params`` alternate weights (P, out, in) and biases (P, out), layer by layer; hidden layers are tanh.
    """
    return layers_forward(population_layers(params, head.features), inputs, head)


def fold_input(
    params: list[torch.Tensor], centre: torch.Tensor, gain: torch.Tensor, features: str = "mlp"
) -> list[torch.Tensor]:
    """The same population acting on raw inputs x instead of (x - centre) * gain (gain > 0): first layer folded
    (``rbf``: (x - centre) * gain - c = (x - centre - c / gain) * gain, so centres and inverse lengthscales)."""
    if features == "rbf":
        return [centre + params[0] / gain, params[1] + torch.log(gain), *params[2:]]
    weight = params[0] * gain
    bias = params[1] - (weight * centre).sum(-1)
    return [weight, bias, *params[2:]]


class Policy(nn.Module):
    """pi(state): action probabilities (..., n_actions) for discrete actions, else a box action (..., dim).

    ``action_low`` / ``action_high`` bound box actions through ``squash`` (tanh or sin, :class:`PolicyHead`); they
    are unused for discrete actions.
    Inputs are the scaled state (and class probabilities), multiplied by ``input_gain`` before the first layer.
    ``features``: ``mlp`` (tanh layers of widths ``hidden``) or ``rbf`` (``bases`` Gaussian radial basis functions,
    PILCO's policy: centres drawn uniformly over [-1, 1] of the scaled input, lengthscales 1 there, whatever the
    gain; output weights 0.1 N(0, 1)).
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
        features: str = "mlp",
        bases: int = 50,
        squash: str = "tanh",
    ):
        super().__init__()
        layers: list[nn.Module] = []
        sizes = [n_inputs, *hidden] if features == "mlp" else [bases]
        if features == "rbf":  # registered before ``net``: parameters() lists them first (population_layers)
            self.centres = nn.Parameter((torch.rand(bases, n_inputs) * 2.0 - 1.0) * input_gain)
            self.log_gain = nn.Parameter(torch.full((n_inputs,), -math.log(input_gain)))
        for a, b in itertools.pairwise(sizes):
            layers += [nn.Linear(a, b), nn.Tanh()]
        last = nn.Linear(sizes[-1], n_outputs)
        with torch.no_grad():  # start close to uniform (discrete) or the box centre
            if features == "rbf":
                last.weight.normal_(0.0, 0.1)
            else:
                last.weight.mul_(0.1)
            last.bias.zero_()
        self.net = nn.Sequential(*layers, last)
        self.features = features
        self.squash = squash
        self.discrete = discrete
        self.logit_bound = logit_bound
        self.input_gain = float(input_gain)
        low = action_low if action_low is not None else -torch.ones(n_outputs)
        high = action_high if action_high is not None else torch.ones(n_outputs)
        self.register_buffer("action_low", low.float())
        self.register_buffer("action_high", high.float())

    @property
    def head(self) -> PolicyHead:
        return PolicyHead(
            self.discrete, self.action_low, self.action_high, self.logit_bound, self.features, self.squash
        )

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
