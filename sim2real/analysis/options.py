"""Options every figure shares, and the signal that a figure has no data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sim2real.analysis.measures import TIME_AXES
from sim2real.analysis.stats import CI_METHODS
from sim2real.analysis.style import FORMATS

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
        threshold: the reward to reach in sim_vs_real, as a fraction of the oracle optimum (0 < threshold <= 1).
    """

    out_dir: Path
    formats: tuple[str, ...] = ("png",)
    window: int = 6
    ci: str = "t"
    time_axis: str = "total"
    threshold: float = 1.0

    def __post_init__(self) -> None:
        if not self.formats or any(f not in FORMATS for f in self.formats):
            raise ValueError(f"formats = {list(self.formats)} must be a non-empty subset of {list(FORMATS)}")
        if self.window < 1:
            raise ValueError(f"window = {self.window} must be at least 1 episode")
        if self.ci not in CI_METHODS:
            raise ValueError(f"ci = {self.ci!r} must be one of {list(CI_METHODS)}")
        if self.time_axis not in TIME_AXES:
            raise ValueError(f"time_axis = {self.time_axis!r} must be one of {list(TIME_AXES)}")
        if not 0 < self.threshold <= 1:
            raise ValueError(f"threshold = {self.threshold} must be a fraction of the optimum in (0, 1]")

    @property
    def time_label(self) -> str:
        """Axis label of the training-time axis."""
        what = "compute + execution" if self.time_axis == "total" else "compute only"
        return f"training time, {what} [min]"
