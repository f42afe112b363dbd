"""What generic code (the runner, the factory) may ask of an env beyond Gymnasium's API, as typed protocols."""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class MeasuredClock(Protocol):
    """An env that may run on a real robot, whose reset and moves are then timed on a wall clock."""

    @property
    def measures_time(self) -> bool:
        """True when a reset's and a move's durations are measured (a real robot), False when modelled."""
        ...
