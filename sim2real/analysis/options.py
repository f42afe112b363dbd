"""Options every figure shares, and the signal that a figure has no data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sim2real.analysis.measures import SUSTAIN_EPISODES, TIME_AXES
from sim2real.analysis.stats import CI_METHODS
from sim2real.analysis.style import FORMATS
from sim2real.core.checks import at_least, one_of, require, within

#: Algorithms drawn with a rolling mean as well (noisy, model-free learners; the paper smooths DQL only).
ROLLING_ALGOS = frozenset({"dqn", "random"})


class FigureSkipped(Exception):
    """A figure whose data is absent; the message says what is missing."""


@dataclass(frozen=True)
class PlotOptions:
    """Settings of one ``sim2real-plot`` call.

    Attributes:
        out_dir: where figures and the summary go.
        formats: file formats of every figure (png, pdf, svg).
        window: episodes in the centred rolling mean of DQL (and the random policy); the paper uses 6.
        ci: ``t`` (Student t-interval over seeds) or ``bootstrap`` (percentile bootstrap over seeds), 95 %.
        time_axis: ``total`` (compute + execution seconds) or ``compute`` (compute seconds only).
        threshold: the reward to reach in sim_vs_real, as a fraction of each run's optimum (0 < threshold <= 1).
        sustain: consecutive training episodes at the optimum that make reaching it sustained (at least 1).
    """

    out_dir: Path
    formats: tuple[str, ...] = ("png",)
    window: int = 6
    ci: str = "t"
    time_axis: str = "total"
    threshold: float = 1.0
    sustain: int = SUSTAIN_EPISODES

    def __post_init__(self) -> None:
        require(
            bool(self.formats) and all(f in FORMATS for f in self.formats),
            f"formats = {list(self.formats)} must be a non-empty subset of {list(FORMATS)}",
        )
        at_least("window", self.window, 1)
        one_of("ci", self.ci, CI_METHODS)
        one_of("time_axis", self.time_axis, TIME_AXES)
        within("threshold", self.threshold, 0.0, 1.0, open_low=True)
        at_least("sustain", self.sustain, 1)

    @property
    def time_label(self) -> str:
        """Axis label of the training-time axis."""
        what = "compute + execution" if self.time_axis == "total" else "compute only"
        return f"training time, {what} [min]"
