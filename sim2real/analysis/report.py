"""Every figure and the summary from a directory of runs: what ``sim2real-plot`` does."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sim2real.analysis.curves import make_curves
from sim2real.analysis.evaluation import make_test_rewards
from sim2real.analysis.groups import RunGroup, group_runs, tied_variant_notes
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.runs import discover_runs
from sim2real.analysis.sim_vs_real import make_sim_vs_real
from sim2real.analysis.summary import write_summary
from sim2real.analysis.sweep import make_lr_sweep
from sim2real.analysis.trajectories import make_trajectories
from sim2real.analysis.transfer_figure import make_transfer

FigureMaker = Callable[[list[RunGroup], PlotOptions, list[str]], list[Path]]

#: Figure name (``--figures``) -> maker. ``summary`` is written last so that it lists every note.
FIGURES: dict[str, FigureMaker] = {
    "curves": lambda groups, options, warn: make_curves(groups, options),
    "lr_sweep": lambda groups, options, warn: make_lr_sweep(groups, options),
    "test_rewards": lambda groups, options, warn: make_test_rewards(groups, options),
    "sim_vs_real": lambda groups, options, warn: make_sim_vs_real(groups, options),
    "trajectories": make_trajectories,
    "transfer": make_transfer,
}
FIGURE_NAMES = (*FIGURES, "summary")


@dataclass
class Report:
    """What one call produced: files written, figures skipped (with why) and warnings about the inputs."""

    runs: int = 0
    groups: int = 0
    written: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def plot_directory(root: Path, options: PlotOptions, figures: tuple[str, ...] = FIGURE_NAMES) -> Report:
    """Find the runs under ``root``, group them and write the requested figures into ``options.out_dir``.

    The output directory itself is not searched for runs. A report with ``runs == 0`` wrote nothing.
    """
    report = Report()
    runs = discover_runs(root, report.warnings, skip=[options.out_dir])
    report.runs = len(runs)
    if not runs:
        return report
    groups = group_runs(runs)
    report.groups = len(groups)
    report.warnings += tied_variant_notes(groups)
    for name in figures:
        if name == "summary":
            continue
        try:
            report.written += FIGURES[name](groups, options, report.warnings)
        except FigureSkipped as why:
            report.skipped[name] = str(why)
    if "summary" in figures:
        notes = [f"{name} skipped: {why}" for name, why in report.skipped.items()] + report.warnings
        report.written += write_summary(groups, options, notes)
    return report
