"""What every learning algorithm provides to the runner.

The runner owns the episode loop, the clocks, the CSV files and the checkpoints; an agent only acts, observes
each transition and learns. Time spent inside these methods is the episode's ``compute_s``. An agent with work to
do before its first episode (compiling) also provides :class:`Preparable`'s ``prepare``: the runner calls it
during set-up, and its time is recorded in the run's ``setup.csv``, never in an episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeAlias, runtime_checkable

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


#: what an agent's set-up found in its compile cache: ``cold`` (compiled anew), ``warm`` (loaded), ``none``
CompileCache: TypeAlias = Literal["cold", "warm", "none"]


@dataclass(frozen=True)
class Preparation:
    """What :meth:`Preparable.prepare` spent: ``compile_s`` wall seconds and ``compile_cpu_s`` CPU seconds (this
    process, all threads, and the compilers it ran) compiling, and what the compile cache held (``compile_cache``)."""

    compile_s: float = 0.0
    compile_cpu_s: float = 0.0
    compile_cache: CompileCache = "none"


@runtime_checkable
class Preparable(Protocol):
    """Optional: an agent that does set-up work before its first episode (compiling for the run's shapes)."""

    def prepare(self) -> Preparation:
        """Do the set-up work now, so that no episode pays for it; say what it cost. Changes no random state and
        nothing the agent's :meth:`Agent.state_dict` holds (a prepared and an unprepared agent act alike)."""
        ...


def prepare_agent(agent: Agent) -> Preparation:
    """Call ``agent.prepare()`` when the agent is :class:`Preparable`; nothing to do otherwise."""
    return agent.prepare() if isinstance(agent, Preparable) else Preparation()
