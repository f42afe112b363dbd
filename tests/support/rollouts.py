"""Deep PILCO's rollout run eagerly and through the compiled runner, for tests that compare the two."""

from __future__ import annotations

import torch

from sim2real.agents.pilco.compiled import RolloutRunner
from sim2real.agents.pilco.rollout import expected_return

Evaluation = tuple[torch.Tensor, torch.Tensor]  #: (objective per candidate, gradient over the policy's parameters)


def eager_and_compiled(problem, policy, noise, runner: RolloutRunner) -> tuple[Evaluation, Evaluation]:
    """The objective of ``policy``'s population and its flattened gradient, first from :func:`expected_return`
    (eager), then from ``runner.evaluate`` (compiled), on the same ``problem`` and ``noise``."""
    results = []
    for evaluate in (
        lambda: expected_return(problem, policy.population(), noise),
        lambda: runner.evaluate(problem, policy.population(), noise),
    ):
        policy.zero_grad()
        objective = evaluate().objective
        objective.sum().backward()
        results.append((objective.detach(), torch.cat([p.grad.flatten() for p in policy.parameters()])))
    return results[0], results[1]
