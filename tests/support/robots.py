"""Backend wrappers the tests share."""

from __future__ import annotations


class VanishingRobot:
    """A backend that raises ``error`` at its move number ``fail_at`` (counting from 0)."""

    def __init__(self, backend, fail_at: int, error: BaseException) -> None:
        self.backend, self.fail_at, self.moves, self.error = backend, fail_at, 0, error
        self.real_time_factor, self.measures_time = backend.real_time_factor, backend.measures_time

    def reset(self, start, seed=None):
        return self.backend.reset(start, seed)

    def move_to(self, goal):
        self.moves += 1
        if self.moves > self.fail_at:
            raise self.error
        return self.backend.move_to(goal)

    def close(self):
        pass
