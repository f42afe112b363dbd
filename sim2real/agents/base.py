"""What every learning algorithm provides to the runner.

The runner owns the episode loop, the clocks, the CSV files and the checkpoints; an agent only acts, observes
each transition and learns. Time spent inside these methods is the episode's ``compute_s``.
"""

from __future__ import annotations

from typing import Any, Protocol, TypeAlias

import numpy as np

#: an action as an agent gives it: a Discrete space's index, or a Box space's array (the space's shape)
Action: TypeAlias = int | np.ndarray


class Agent(Protocol):
    """An algorithm driven by :mod:`sim2real.experiment.runner`."""

    def act(self, obs: np.ndarray, explore: bool) -> Action:
        """The action for ``obs``; ``explore`` is True while training and False in test episodes (greedy)."""
        ...

    def observe(
        self,
        obs: np.ndarray,
        action: Action,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Record one transition (and learn from it, for per-step learners such as DQN). Training only."""
        ...

    def end_episode(self) -> dict[str, float]:
        """Learn from the finished training episode (per-episode learners such as Deep PILCO).

        Returns diagnostics (losses, number of skipped steps, ...) for the log; may be empty.
        """
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: weights, optimiser state, replay buffer or data set, RNGs."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        ...
