"""The policy's two feature kinds (tanh MLP, PILCO's radial basis functions): one forward for acting, gradient
search and CMA-ES populations, and the first layer folded onto raw inputs without changing what it computes."""

import math

import pytest
import torch

from sim2real.agents.pilco.params import PilcoParams
from sim2real.agents.pilco.policy import Policy, PolicyHead, fold_input, layers_forward, population_layers


def _policy(features: str, gain: float = 2.0) -> Policy:
    torch.manual_seed(0)
    bound = 10.0 * torch.ones(1)
    return Policy(5, 1, hidden=[8], discrete=False, action_low=-bound, action_high=bound, features=features,
                  bases=7, input_gain=gain)  # fmt: skip


@pytest.mark.parametrize("features", ["mlp", "rbf"])
def test_folding_the_input_map_changes_nothing_it_computes(features):
    policy = _policy(features)
    raw = torch.randn(6, 5, generator=torch.Generator().manual_seed(1))
    centre, gain = torch.randn(5), torch.rand(5) + 0.5
    scaled = policy((raw - centre) * gain / policy.input_gain)  # the module multiplies by its gain itself
    params = fold_input(policy.population(), centre, gain, features)
    folded = layers_forward(population_layers(params, features), raw.unsqueeze(0), policy.head)[0]
    assert torch.allclose(scaled, folded, atol=1e-5)


@pytest.mark.parametrize("features", ["mlp", "rbf"])
def test_a_population_evaluates_each_member_as_the_module_does(features):
    policy = _policy(features)
    flat = policy.flat()
    population = torch.stack([flat, flat + 0.1 * torch.randn_like(flat)])
    inputs = torch.randn(4, 5)
    params = policy.unflatten(population)
    outputs = layers_forward(population_layers(params, features), inputs.unsqueeze(0), policy.head)
    assert outputs.shape == (2, 4, 1)
    assert torch.allclose(outputs[0], policy(inputs / policy.input_gain), atol=1e-6)
    assert not torch.allclose(outputs[1], outputs[0])


def test_radial_basis_policy_has_pilcos_parameters_and_starts_the_same_whatever_the_gain():
    policy, wider = _policy("rbf", gain=1.0), _policy("rbf", gain=5.0)
    shapes = [tuple(p.shape) for p in policy.parameters()]
    assert shapes == [(7, 5), (5,), (1, 7), (1,)]  # centres, log inverse lengthscales, output weight and bias
    assert policy.centres.abs().max() <= 1.0
    inputs = torch.rand(3, 5) * 2 - 1  # scaled inputs
    assert torch.allclose(policy(inputs), wider(inputs), atol=1e-5)
    basis = torch.exp(-0.5 * ((inputs[0] - policy.centres) ** 2).sum(-1))  # lengthscale 1 in scaled units
    expected = 10.0 * torch.tanh(policy.net[-1](basis.unsqueeze(0)))
    assert torch.allclose(policy(inputs[:1]), expected, atol=1e-5)


def test_a_sine_squashed_box_action_stays_in_its_bounds_and_keeps_a_gradient_at_them():
    low, high = torch.tensor([-10.0]), torch.tensor([10.0])
    raw = torch.tensor([[0.0], [0.3], [math.pi / 2], [7.0]], requires_grad=True)
    for squash, expected in (("sin", torch.sin), ("tanh", torch.tanh)):
        head = PolicyHead(False, low, high, None, "mlp", squash)
        action = head(raw)
        assert torch.allclose(action, 10.0 * expected(raw.detach()))
        assert torch.all(action.abs() <= 10.0)
        (grad,) = torch.autograd.grad(action[3].sum(), raw)
        if squash == "sin":  # past the bound the sine turns back: a policy pushed there can return
            assert abs(grad[3].item()) > 5.0
        else:  # tanh's plateau: almost nothing to follow back
            assert abs(grad[3].item()) < 1e-4


def test_the_policy_squash_is_a_checked_choice_the_policy_uses():
    with pytest.raises(ValueError, match=r"algo\.policy_squash = 'cos' must be one of"):
        PilcoParams(policy_squash="cos")
    policy = Policy(
        2, 1, hidden=[4], discrete=False, action_low=-torch.ones(1), action_high=torch.ones(1), squash="sin"
    )
    assert policy.head.squash == "sin"
