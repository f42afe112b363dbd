"""Progress over episodes: a tqdm bar on a terminal, plain log lines (no escape codes) anywhere else."""

from __future__ import annotations

import logging
import sys
from typing import TextIO

from tqdm import tqdm

log = logging.getLogger("sim2real.train")


class Progress:
    """Reports each finished episode: last reward, cumulative compute and execution time.

    Args:
        total: episodes in the whole run (training + test).
        done: episodes already finished (a resumed run).
        enabled: False prints nothing per episode.
        log_every: without a terminal, a plain line every this many episodes (and the last one); 0 = none.
        stream: where the bar goes (stderr); the bar is used only when it is a terminal.
    """

    def __init__(self, total: int, done: int, enabled: bool, log_every: int, stream: TextIO | None = None) -> None:
        stream = stream or sys.stderr
        self.total = total
        self.done = done
        self.enabled = enabled
        self.log_every = log_every
        use_bar = enabled and stream.isatty()
        self._bar = tqdm(total=total, initial=done, file=stream, unit="ep", dynamic_ncols=True) if use_bar else None

    def update(self, phase: str, episode: int, reward: float, compute_s: float, exec_s: float) -> None:
        """One episode finished; ``compute_s`` and ``exec_s`` are totals since training began, seconds."""
        self.done += 1
        if self._bar is not None:
            self._bar.set_description(phase, refresh=False)
            postfix = {"reward": f"{reward:g}", "compute": f"{compute_s:.2f}s", "exec": f"{exec_s:.0f}s"}
            self._bar.set_postfix(ordered_dict=postfix, refresh=False)
            self._bar.update(1)
            return
        last = self.done == self.total
        if self.enabled and self.log_every and (self.done % self.log_every == 0 or last):
            log.info(
                "%s episode %d (%d/%d): reward %g, compute %.2f s, exec %.1f s so far",
                phase, episode, self.done, self.total, reward, compute_s, exec_s,
            )  # fmt: skip

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
