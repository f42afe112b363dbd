"""What generic code (the runner, the factory) may ask of an env beyond Gymnasium's API, as typed protocols."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import gymnasium as gym


@runtime_checkable
class MeasuredClock(Protocol):
    """An env that may run on a real robot, whose reset and moves are then timed on a wall clock."""

    @property
    def measures_time(self) -> bool:
        """True when a reset's and a move's durations are measured (a real robot), False when modelled."""
        ...


def runs_on_wall_clock(env: gym.Env) -> bool:
    """Whether ``env`` (wrappers allowed) runs on a real robot: its base env is a :class:`MeasuredClock` that
    measures time."""
    unwrapped = env.unwrapped
    return isinstance(unwrapped, MeasuredClock) and unwrapped.measures_time
