"""What every learning algorithm provides to the runner.

The runner owns the episode loop, the clocks, the CSV files and the checkpoints; an agent only acts, observes
each transition and learns. Time spent inside these methods is the episode's ``compute_s``. An agent with work to
do before its first episode (compiling) also provides :class:`Preparable`'s ``prepare``: the runner calls it
during set-up, and its time is recorded in the run's ``setup.csv``, never in an episode. An agent that can start
from what an earlier run recorded (``algo.init_from``) is :class:`WarmStartable`.

Each algorithm registers (:mod:`sim2real.agents.registry`) a params dataclass that is an
:class:`AlgorithmParams` and an :class:`AgentFactory` that builds its agent.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, TypeAlias, runtime_checkable

import gymnasium as gym
import numpy as np

if TYPE_CHECKING:  # torch: only where a model is built
    from sim2real.envs.task_model import TaskModel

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


class AlgorithmParams(Protocol):
    """What the runner reads of every algorithm's params dataclass (the schema of ``conf/algo/<name>.yaml``)."""

    #: the algorithm (``algo.name``): its registry entry and the CSV ``algo`` column
    name: str
    #: the algorithm's own default of ``train.episodes``
    train_episodes: int


class AgentFactory(Protocol):
    """An algorithm's ``make_agent``: its agent for ``env``, seeded with ``seed``.

    ``task`` is the task's differentiable model for model-based agents (Deep PILCO), None on the arena (whose
    model the agent builds from the env) and for model-free ones.

    Raises:
        ValueError: the env's spaces do not suit the algorithm (or a value only the env can check is out of range).
        TypeError: a model-based agent got no model of a task it cannot model itself.
    """

    def __call__(self, params: Any, env: gym.Env, seed: int, *, task: TaskModel | None = None) -> Agent: ...


@dataclass(frozen=True)
class RecordedRun:
    """What an earlier run recorded, as plain data, for a warm start (``algo.init_from``).

    Attributes:
        source: the run dir, as given.
        agent_state: the agent state of its checkpoint (whatever algorithm wrote it); None without a checkpoint.
        steps: its ``steps.csv`` train rows as columns (column name -> array of shape (N,)), episode by episode in
            time order; None when it has no steps.csv.
    """

    source: str
    agent_state: dict[str, Any] | None
    steps: Mapping[str, np.ndarray] | None


@runtime_checkable
class WarmStartable(Protocol):
    """Optional: an agent that can start from what an earlier run recorded (its data, and maybe its model)."""

    def warm_start(self, run: RecordedRun, *, with_model: bool) -> None:
        """Take ``run``'s data (and its model too when ``with_model``).

        Raises:
            ValueError: the agent cannot use what ``run`` holds (naming ``run.source``).
        """
        ...


@runtime_checkable
class WarmStartSettings(Protocol):
    """Optional: an algorithm's params that can ask for a warm start."""

    #: the earlier run dir to start from; None: none
    init_from: str | None
    #: take its model too, not only its data
    init_model: bool
