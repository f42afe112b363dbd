"""What a model-based learner needs to know about a task besides its Gymnasium spaces: a differentiable reward.

A :class:`TaskModel` describes one environment for learners that plan on a learned model (Deep PILCO, ``algo=pilco``);
it does not depend on any learner. The observation vector is split into *state dims* (those the model learns), of
which some are *categorical* (an integer class 0 .. C-1 stored as a float, e.g. a count of visible enemies) and the
rest *continuous*. Every function below receives tensors in observation units:

- ``state``, ``next_state``: ``(..., Dc)``, the continuous state dims in increasing observation-index order
  (with no categorical dims and ``state_dims`` None that is the whole observation);
- ``action``: ``(..., Da)`` in the env's units for a ``Box`` action space (already inside its bounds), or
  ``(..., n)`` action probabilities / one-hot rows for ``Discrete(n)``;
- ``class_probs``: one tensor ``(..., C_j)`` per categorical dim (the same order), the probabilities of the
  *next* state's classes;

where ``...`` are batch dims the learner chooses (e.g. population x particles x branches). They return ``(...)``.
Write them with differentiable torch operations: the learner back-propagates through them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import torch

if TYPE_CHECKING:
    from sim2real.world.grid import Grid

#: reward(state, action, next_state, class_probs) -> expected reward of the transition (...)
RewardFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, list[torch.Tensor]], torch.Tensor]
#: termination(state, action, next_state, class_probs) -> probability in [0, 1] that the transition ends the
#: episode (...); a smooth (sigmoid) edge gives the learner a gradient, a hard 0/1 indicator stops reward only
TerminationFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, list[torch.Tensor]], torch.Tensor]
#: sample_start(n, generator) -> n reset observations (n, D_obs) float32: the env's start-state distribution
StartSampler = Callable[[int, torch.Generator], torch.Tensor]
#: feasible(state) -> probability in [0, 1] that a continuous state (..., Dc) can occur at all (..., ), e.g. 0
#: outside a field or inside a known obstacle; need not be differentiable
FeasibleFn = Callable[[torch.Tensor], torch.Tensor]
#: angles observed as their cosine and sine: one (cosine index, sine index) pair of state dims each
AnglePairs = tuple[tuple[int, int], ...]
#: where planned rollouts start: the reset observations seen so far, a Gaussian fitted to them, or a sampler
StartChoice = Literal["observed", "gaussian"]


@dataclass(frozen=True, kw_only=True)
class TaskModel:
    """A task as a model-based learner sees it (the env supplies the spaces).

    Attributes:
        reward: the differentiable reward of one transition, :data:`RewardFn`; its sum over an episode should be
            the env's return (or a smooth stand-in for it, e.g. a saturating cost instead of an indicator).
        episode_length: steps per episode (the env's time limit), the longest useful planning horizon.
        termination: optional :data:`TerminationFn`; in a planned rollout, reward stops accumulating with the
            probability that the episode has ended. None: episodes only end by the time limit.
        categorical: observation index -> number of classes, for integer-valued dims (values 0 .. C-1), predicted
            as class probabilities; every other state dim is continuous.
        state_dims: observation indices the learner models (default: all); the others are ignored.
        start: where planned rollouts start: ``"observed"`` (resample the reset observations seen so far),
            ``"gaussian"`` (a Gaussian fitted to them: continuous dims; categorical dims resampled) or a
            :data:`StartSampler` (the env's own start distribution, e.g. Pendulum's uniform angle).
        state_scale: optional (low, high) of the continuous state dims (observation units, Dc each) that learners
            scale to [-1, 1]; None: the observation space's bounds where finite, else the data's mean and
            standard deviation at the first model fit.
        feasible: optional :data:`FeasibleFn`, what the task knows of where the system can be (the arena: its
            map's free cells). A learner leaves a predicted move that would end where the system cannot be in
            the state it started from (a move into a wall keeps the robot in its cell, as the arena's backends
            do). None: every state can occur.
        angles: the angles the observation holds as their cosine and sine, one (cos index, sin index) pair of
            observation indices each (continuous state dims). Deep PILCO then learns an angle's change (rad)
            instead of its cosine's and sine's, and turns the planned state by it (``algo.angle_change``).
        name: a label for logs.
    """

    reward: RewardFn
    episode_length: int
    termination: TerminationFn | None = None
    categorical: Mapping[int, int] = field(default_factory=dict)
    state_dims: tuple[int, ...] | None = None
    start: StartChoice | StartSampler = "observed"
    state_scale: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    feasible: FeasibleFn | None = None
    angles: AnglePairs = ()
    name: str = "task"

    def __post_init__(self) -> None:
        if not callable(self.reward):
            raise TypeError(f"TaskModel {self.name}: reward must be callable, got {self.reward!r}")
        for key in ("termination", "feasible"):
            if getattr(self, key) is not None and not callable(getattr(self, key)):
                raise TypeError(f"TaskModel {self.name}: {key} must be callable or None")
        if not (isinstance(self.episode_length, int) and self.episode_length >= 1):
            raise ValueError(f"TaskModel {self.name}: episode_length = {self.episode_length!r} must be an int >= 1")
        if not (callable(self.start) or self.start in ("observed", "gaussian")):
            raise ValueError(f"TaskModel {self.name}: start = {self.start!r} must be observed, gaussian or a sampler")
        bad = {d: c for d, c in self.categorical.items() if not (int(c) >= 2)}
        if bad:
            raise ValueError(f"TaskModel {self.name}: categorical dims need at least 2 classes, got {bad}")
        indices = [i for pair in self.angles for i in pair]
        if any(len(pair) != 2 for pair in self.angles) or len(set(indices)) != len(indices):
            raise ValueError(f"TaskModel {self.name}: angles = {self.angles!r} must be distinct (cos, sin) index pairs")
        if set(indices) & set(self.categorical):
            raise ValueError(f"TaskModel {self.name}: angles = {self.angles!r} name categorical dims")


def arena_task_model(env: Any) -> TaskModel:
    """The arena's task (:class:`sim2real.envs.arena_env.ArenaEnv`): reward = P(N_E = target) of the next state.

    The learned state is the estimated x, y (continuous, metres) and N_E (categorical, 0 .. detection slots); the
    enemy slots are left out (the enemies never move, so they are a function of the position). Rollouts start
    from the observed resets (the arena always starts in the case's start cell). Feasible states: inside a free
    cell of the grid on the robot's (nominal) map.
    """
    base = env.unwrapped
    count_dim = base.observation_space.shape[0] - 1
    target = int(base.target)

    def reward(
        state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor, class_probs: list[torch.Tensor]
    ) -> torch.Tensor:
        return class_probs[0][..., target]

    return TaskModel(
        reward=reward,
        episode_length=int(base.episode_length),
        categorical={count_dim: int(base.slots) + 1},
        state_dims=(0, 1, count_dim),
        start="observed",
        feasible=free_cell_lookup(base.world.grid),
        name="arena",
    )


def free_cell_lookup(grid: Grid) -> FeasibleFn:
    """:data:`FeasibleFn` of a decision grid: 1 where the continuous state's first two dims (x, y, map frame,
    metres) lie in a free cell, 0 in a blocked cell or off the grid."""
    free = torch.from_numpy(np.array(grid.free, dtype=np.float32)).flatten()
    n_rows, n_cols = grid.shape
    size = float(grid.cell_size)
    centre_x, centre_y = grid.centre((0, 0))
    x0, y0 = centre_x - 0.5 * size, centre_y - 0.5 * size

    def feasible(state: torch.Tensor) -> torch.Tensor:
        col = torch.floor((state[..., 0] - x0) / size).nan_to_num(-1.0)
        row = torch.floor((state[..., 1] - y0) / size).nan_to_num(-1.0)
        inside = (row >= 0) & (row < n_rows) & (col >= 0) & (col < n_cols)
        index = (row.clamp(0, n_rows - 1) * n_cols + col.clamp(0, n_cols - 1)).long()
        return torch.where(inside, free[index], torch.zeros(()))

    return feasible
