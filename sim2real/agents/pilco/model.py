"""The dynamics model: an MC-dropout Bayesian neural network over normalised inputs and outputs.

Inputs: the scaled continuous state, optionally the categorical state as one-hot / probabilities, and the action
(one-hot for discrete actions, scaled to [-1, 1] for boxes). Outputs: the normalised change of the continuous state
(Gaussian, learned homoscedastic noise) and one logit vector per categorical state dimension of the *next* state.

The change of an angle observed as its cosine and sine (an *angle pair* of continuous dims, (cos index, sin index))
is the angle's own change, wrapped to [-pi, pi) radians, in the cosine's slot, and 0 in the sine's:
:func:`state_change` makes those targets from data and :func:`apply_change` turns a state by a predicted change,
so a predicted next state stays on the unit circle however far the pole swings in a step.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import cast

import torch
from torch import nn
from torch.nn import functional as F

from sim2real.envs.task_model import AnglePairs


def state_change(state: torch.Tensor, next_state: torch.Tensor, angle_pairs: AnglePairs = ()) -> torch.Tensor:
    """What the model learns to predict of a transition (..., Dc) -> (..., Dc), state units: next_state - state,
    except for each angle pair the angle's change (rad, wrapped to [-pi, pi)) in the cosine's slot and 0 in the
    sine's (module docstring)."""
    change = next_state - state
    if not angle_pairs:
        return change
    columns = list(change.unbind(-1))
    for cos_i, sin_i in angle_pairs:
        turn = torch.atan2(next_state[..., sin_i], next_state[..., cos_i]) - torch.atan2(
            state[..., sin_i], state[..., cos_i]
        )
        columns[cos_i] = torch.remainder(turn + math.pi, 2.0 * math.pi) - math.pi
        columns[sin_i] = torch.zeros_like(turn)
    return torch.stack(columns, -1)


def apply_change(state: torch.Tensor, change: torch.Tensor, angle_pairs: AnglePairs = ()) -> torch.Tensor:
    """The next state (..., Dc) of ``state`` after a predicted :func:`state_change` (..., Dc): state + change,
    except that each angle pair is set to the cosine and sine of its angle, atan2(sin, cos), turned by the change
    in the cosine's slot (the sine's slot is not read)."""
    moved = state + change
    if not angle_pairs:
        return moved
    columns = list(moved.unbind(-1))
    for cos_i, sin_i in angle_pairs:
        angle = torch.atan2(state[..., sin_i], state[..., cos_i]) + change[..., cos_i]
        columns[cos_i], columns[sin_i] = torch.cos(angle), torch.sin(angle)
    return torch.stack(columns, -1)


def angle_noise(noise_var: torch.Tensor, angle_pairs: AnglePairs, placement: str = "none") -> torch.Tensor:
    """Aleatoric variances (Dc,) of the next state for the rollouts, from the model's (Dc,), where an angle's sits
    in its cosine's slot (the variance of its change, rad^2) and its sine's slot holds nothing.

    ``placement`` ``none``: 0 on the angle's cosine and sine; its change is the integral of the angular velocity,
    whose noise the rollout adds and integrates at the next step. ``cosine``: the angle's variance stays on its
    cosine alone (0 on the sine): radial at upright and hanging down, where the next step's atan2 does not see
    it, a turn of the angle only mid-swing. Every other dim as it is. Noise along the circle, the angle's own,
    lost every catch of the swing-up (the results pages).
    """
    if not angle_pairs:
        return noise_var
    placed = noise_var.clone()
    for cos_i, sin_i in angle_pairs:
        placed[sin_i] = 0.0
        if placement == "none":
            placed[cos_i] = 0.0
    return placed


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

    delta_mean: torch.Tensor  #: (Dc,) state units
    delta_std: torch.Tensor  #: (Dc,) state units

    def __init__(
        self,
        n_inputs: int,
        n_continuous: int,
        *,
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

    def noise_var(self, min_std: float, normalised_std: torch.Tensor | None = None) -> torch.Tensor:
        """Aleatoric variance of the continuous state change, state units squared (n_continuous,): the learned
        noise, or ``normalised_std`` (n_continuous,) in its place (normalised delta units)."""
        learned = self.log_noise_std.exp() if normalised_std is None else normalised_std
        std = torch.clamp(learned, min=min_std) * self.delta_std
        return std**2

    def residual_std(self, data: TransitionBatch) -> torch.Tensor:
        """RMS error (n_continuous,) of the mean network (no dropout) on ``data``'s deltas, normalised delta units:
        the noise that the data show about the mean prediction, where the learned noise also covers the spread of
        the dropout samples it was fitted with."""
        with torch.no_grad():
            mean, _ = self(data.inputs, None)  # no masks: the mean network
            target = (data.deltas - self.delta_mean) / self.delta_std
            return (mean - target).pow(2).mean(0).sqrt()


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


def model_step(
    model: DropoutDynamics,
    optimiser: torch.optim.Optimizer,
    data: TransitionBatch,
    *,
    batch_size: int,
    min_std: float,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor] | None:
    """One Adam step on a random minibatch with fresh dropout masks; (NLL, CE) or None when the loss is not finite."""
    n = data.inputs.shape[0]
    index = torch.randint(n, (min(batch_size, n),), generator=generator)
    loss, nll, ce = model_loss(model, data.rows(index), model.draw_masks(len(index), generator), min_std)
    if not torch.isfinite(loss):
        return None
    optimiser.zero_grad(set_to_none=True)
    loss.backward()
    optimiser.step()
    return nll.detach(), ce.detach()


def fit_model(
    model: DropoutDynamics,
    optimiser: torch.optim.Optimizer,
    data: TransitionBatch,
    *,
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
        if len(data.deltas) > 1:
            model.delta_std.copy_(data.deltas.std(0, correction=0).clamp(min=1e-2))
        else:
            model.delta_std.fill_(1.0)
    skipped, last = 0, None
    model.train()
    for _ in range(iterations):
        losses = model_step(model, optimiser, data, batch_size=batch_size, min_std=min_std, generator=generator)
        skipped += losses is None
        last = losses if losses is not None else last
    nll, ce = (float("nan"), float("nan")) if last is None else (float(last[0]), float(last[1]))
    restored = not all(torch.isfinite(p).all() for p in model.parameters())
    if restored:
        model.load_state_dict(backup)
    return {"model_nll": nll, "model_ce": ce, "model_skipped_steps": float(skipped), "model_restored": float(restored)}


@dataclass
class FrozenDynamics:
    """A detached snapshot of :class:`DropoutDynamics` for policy search, with the fixed affine maps folded in.

    The model's parameters are constants while a policy is optimised, so no weight gradients are computed and the
    state scaler, the action encoding and the delta normaliser are folded into the first and last layers: the
    snapshot reads raw states (state units) and raw actions and returns the raw next state.

    Attributes (``h`` = first hidden width, ``Dc`` continuous dims, ``C`` = sum of the class counts):
        state_w: (h, Dc) first-layer weights of the raw state; ``first_b`` (h,) the folded bias.
        class_w: (h, C) first-layer weights of the class probabilities (``categorical_inputs``), else None.
        action_w: (h, A) first-layer weights of the raw box action, or (n, h) rows per discrete action (a table).
        hidden: the further transition layers, (weight (out, in), bias (out,)) each.
        delta_w, delta_b: (Dc, h_last), (Dc,): next state = state + h @ delta_w.T + delta_b, state units (an
            angle turned by its change instead, :func:`apply_change`).
        observe: the observation net on the raw next state (first layer folded), then ``class_w_out``/``class_b``
            (C, h_obs), (C,); empty when the class heads read the transition features (``class_from_transition``).
        noise_var: (Dc,) aleatoric variance, state units squared (an angle's as :func:`angle_noise` places it).
        classes: classes per categorical dim.
        angle_pairs: (cos, sin) indices of the angles whose change the model predicts (:func:`apply_change`).
    """

    state_w: torch.Tensor
    first_b: torch.Tensor
    class_w: torch.Tensor | None
    action_w: torch.Tensor
    hidden: list[tuple[torch.Tensor, torch.Tensor]]
    delta_w: torch.Tensor
    delta_b: torch.Tensor
    observe: list[tuple[torch.Tensor, torch.Tensor]]
    class_w_out: torch.Tensor
    class_b: torch.Tensor
    noise_var: torch.Tensor
    classes: list[int] = field(default_factory=list)
    class_from_transition: bool = False
    angle_pairs: AnglePairs = ()
    _derived: dict[str, torch.Tensor] = field(default_factory=dict, repr=False, compare=False)

    def noise_diag(self) -> torch.Tensor:
        """diag(noise_var) (Dc, Dc), made once per snapshot (the eager rollout adds it every step)."""
        if "noise_diag" not in self._derived:
            self._derived["noise_diag"] = torch.diag(self.noise_var)
        return self._derived["noise_diag"]

    def transposed(self) -> dict[str, torch.Tensor]:
        """The transition's weights as (in, out) matrices for 2-D products, made once per snapshot: ``state``,
        ``class`` (with categorical inputs), ``action`` (a box action's, (A, h)), ``hidden0``, ``hidden1``, ... and
        ``delta``."""
        if "state" not in self._derived:
            self._derived["state"] = self.state_w.T.contiguous()
            self._derived["action"] = self.action_w.T.contiguous()
            if self.class_w is not None:
                self._derived["class"] = self.class_w.T.contiguous()
            for i, (weight, _) in enumerate(self.hidden):
                self._derived[f"hidden{i}"] = weight.T.contiguous()
            self._derived["delta"] = self.delta_w.T.contiguous()
        return self._derived


def freeze_dynamics(
    model: DropoutDynamics,
    centre: torch.Tensor,
    scale: torch.Tensor,
    *,
    n_class_inputs: int,
    discrete_actions: bool,
    action_low: torch.Tensor | None = None,
    action_high: torch.Tensor | None = None,
    min_noise_std: float,
    noise_std: torch.Tensor | None = None,
    angle_pairs: AnglePairs = (),
    angle_noise_placement: str = "none",
) -> FrozenDynamics:
    """Snapshot ``model`` for a state scaler ``(s - centre) / scale`` and the action encoding of the agent.

    Model inputs are [scaled state (Dc), class probabilities (``n_class_inputs``), action encoding]; a box action
    a is encoded as 2 (a - low) / (high - low) - 1, a discrete one as one-hot. ``angle_pairs``: the angles whose
    change the model was fitted to (:func:`state_change`), their noise placed by ``angle_noise_placement``
    (:func:`angle_noise`).
    """
    with torch.no_grad():
        inv = 1.0 / scale
        n_cont = centre.shape[0]
        first = cast(nn.Linear, model.hidden_layers[0])
        w, b = first.weight.detach(), first.bias.detach()
        w_state = w[:, :n_cont] * inv
        bias = b - w_state @ centre
        w_class = w[:, n_cont : n_cont + n_class_inputs].clone() if n_class_inputs else None
        w_action = w[:, n_cont + n_class_inputs :]
        if discrete_actions:
            action_w = w_action.T.contiguous()  # (n, h): the first-layer term of each action
        else:
            if action_low is None or action_high is None:
                raise ValueError("a box action needs action_low and action_high")
            gain = 2.0 / (action_high - action_low)
            action_w = (w_action * gain).contiguous()
            bias = bias + w_action @ (-action_low * gain - 1.0)
        hidden = [
            (layer.weight.detach().clone(), layer.bias.detach().clone()) for layer in _linears(model.hidden_layers)[1:]
        ]
        std, mean = model.delta_std, model.delta_mean
        delta_w = model.delta_head.weight.detach() * std.unsqueeze(1)
        delta_b = model.delta_head.bias.detach() * std + mean
        observe = []
        for i, layer in enumerate(_linears(model.class_layers)):
            lw, lb = layer.weight.detach(), layer.bias.detach()
            if i == 0:
                lw = lw * inv
                lb = lb - lw @ centre
            observe.append((lw.clone(), lb.clone()))
        return FrozenDynamics(
            state_w=w_state.contiguous(),
            first_b=bias,
            class_w=w_class,
            action_w=action_w,
            hidden=hidden,
            delta_w=delta_w.contiguous(),
            delta_b=delta_b,
            observe=observe,
            class_w_out=model.class_head.weight.detach().clone(),
            class_b=model.class_head.bias.detach().clone(),
            noise_var=angle_noise(
                model.noise_var(min_noise_std, noise_std).detach().clone(), angle_pairs, angle_noise_placement
            ),
            classes=list(model.classes),
            class_from_transition=not model.observes_state,
            angle_pairs=tuple(angle_pairs),
        )


def _linears(layers: nn.ModuleList) -> list[nn.Linear]:
    """The linear layers of a model's ModuleList (typed)."""
    return [cast(nn.Linear, layer) for layer in layers]
