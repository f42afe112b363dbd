"""Whether the task's reward gives Deep PILCO anything to learn from: how much it varies with the state, over the
transitions seen so far, against how much it varies with the action.

A planner looks ``horizon`` steps ahead of the states it starts from. A sparse reward that no episode has come near
(MountainCarContinuous' goal bonus) is flat over everything the model knows, so the only part of the reward that
the policy search can change is what depends on the action (an action cost): it learns to do nothing. This check
says so instead of leaving the user to guess.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch

from sim2real.agents.pilco.spec import PilcoSpec

log = logging.getLogger("sim2real.agents.pilco")

#: the state must move the reward at least this fraction of what the action moves it ...
STATE_TO_ACTION = 0.01
#: ... and at least this fraction of the reward's largest magnitude over the data
RELATIVE_FLAT = 1e-6


@dataclass(frozen=True)
class RewardSignal:
    """The spreads (max - min, reward units) of the task's reward over the recorded transitions.

    ``state``: every transition's (state, next state) with one fixed action (the first recorded one);
    ``action``: the first transition's (state, next state) with every recorded action.
    """

    state: float
    action: float
    scale: float  #: the largest |reward| over the transitions as recorded
    transitions: int

    @property
    def flat(self) -> bool:
        """True when the state barely moves the reward: nothing but the action cost to optimise (or nothing)."""
        return self.state <= max(RELATIVE_FLAT * self.scale, STATE_TO_ACTION * self.action, 1e-12)

    def message(self, horizon: int) -> str:
        return (
            f"Deep PILCO: over the {self.transitions} transitions seen so far the task's reward varies by "
            f"{self.state:.3g} with the state and by {self.action:.3g} with the action, so the policy search has "
            "nothing to go on but the action (it learns to do nothing). A sparse reward that no episode has come "
            f"near is out of the planner's sight ({horizon} steps ahead of the states it has seen): shape the "
            "reward (a smooth distance to the goal), lengthen algo.horizon, or give it exploring episodes "
            "(algo.random_episodes); see docs/guide/tasks.md, 'When the reward is the problem'"
        )


def reward_signal(
    task: PilcoSpec, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, n_actions: int | None
) -> RewardSignal:
    """The reward's spreads over recorded transitions ``obs`` (N, D), ``actions`` (N,) or (N, Da), ``next_obs``.

    Discrete actions (``n_actions``) enter the reward as one-hot rows, box actions as they were recorded;
    categorical dims as one-hot rows of the next observation's classes.
    """
    cont, _ = (torch.as_tensor(a) for a in task.split(obs))
    next_cont, next_classes = (torch.as_tensor(a) for a in task.split(next_obs))
    if n_actions is not None:
        action = torch.nn.functional.one_hot(torch.as_tensor(actions, dtype=torch.int64), n_actions).float()
    else:
        action = torch.as_tensor(actions, dtype=torch.float32).reshape(len(actions), -1)
    probs = [torch.nn.functional.one_hot(next_classes[:, j], c).float() for j, c in enumerate(task.classes)]
    reward = task.model.reward
    n = len(cont)
    with torch.no_grad():
        recorded = reward(cont, action, next_cont, probs)
        by_state = reward(cont, action[:1].expand(n, -1), next_cont, probs)
        by_action = reward(
            cont[:1].expand(n, -1), action, next_cont[:1].expand(n, -1), [p[:1].expand(n, -1) for p in probs]
        )
    spread = lambda r: float(r.max() - r.min()) if r.numel() else 0.0  # noqa: E731
    return RewardSignal(
        state=spread(by_state), action=spread(by_action), scale=float(recorded.abs().max()), transitions=n
    )
