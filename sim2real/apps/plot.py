"""``sim2real-plot DIR``: the paper's figures and a summary table from every run found under DIR.

Exit status: 0 when something was written, 1 when no usable run was found, 2 for bad options.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from sim2real.analysis.measures import SUSTAIN_EPISODES, TIME_AXES
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.report import FIGURE_NAMES, Report, plot_directory
from sim2real.analysis.stats import CI_METHODS
from sim2real.analysis.style import FORMATS


def _names(text: str, allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in allowed]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown {what} {unknown or text!r}; choose from {','.join(allowed)}")
    return names


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sim2real-plot",
        description="Figures (training curves, learning-rate sweep, test rewards, sim vs real, trajectories) and "
        "summary.csv/.md from the sim2real-train runs found under DIR (searched recursively).",
    )
    parser.add_argument("dir", type=Path, metavar="DIR", help="a run directory or any folder above runs (outputs/)")
    parser.add_argument("--out", type=Path, help="output folder (default: DIR/plots)")
    parser.add_argument(
        "--formats", type=lambda t: _names(t, FORMATS, "format"), default=("png",), help="comma list of png,pdf,svg"
    )
    parser.add_argument(
        "--figures",
        type=lambda t: _names(t, FIGURE_NAMES, "figure"),
        default=FIGURE_NAMES,
        help=f"comma list of {','.join(FIGURE_NAMES)} (default: all)",
    )
    parser.add_argument("--window", type=int, default=6, help="episodes in the DQL rolling mean (default 6)")
    parser.add_argument("--ci", choices=CI_METHODS, default="t", help="95 %% band: t-interval or bootstrap over seeds")
    parser.add_argument(
        "--time-axis", choices=TIME_AXES, default="total", help="training time: compute + execution, or compute only"
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=1.0,
        help="sim_vs_real: training reward to reach, as a fraction of each run's optimum (default 1.0)",
    )
    parser.add_argument(
        "--sustain",
        type=int,
        default=SUSTAIN_EPISODES,
        help="consecutive training episodes at the optimum that make reaching it sustained "
        f"(default {SUSTAIN_EPISODES})",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="print only the list of written files")
    return parser


def _print_report(report: Report, quiet: bool) -> None:
    if not quiet:
        for warning in report.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        for name, why in report.skipped.items():
            print(f"note: {name} skipped: {why}", file=sys.stderr)
        print(f"{report.runs} run(s) in {report.groups} group(s); wrote {len(report.written)} file(s):")
    for path in report.written:
        print(f"  {path}")


def _writable_folder(out: Path) -> str:
    """Why ``out`` cannot take the figures ("" when it can): it is a file, cannot be created, or refuses a write."""
    if out.exists() and not out.is_dir():
        return f"--out {out} is a file, not a folder"
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        return f"--out {out} cannot be written ({err.strerror or err})"
    return ""


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sim2real-plot``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.dir.is_dir():
        parser.error(f"DIR {args.dir} is not a directory")
    try:
        options = PlotOptions(
            out_dir=args.out or args.dir / "plots",
            formats=args.formats,
            window=args.window,
            ci=args.ci,
            time_axis=args.time_axis,
            threshold=args.threshold,
            sustain=args.sustain,
        )
    except ValueError as err:
        parser.error(str(err))
    created = not options.out_dir.exists()
    if why := _writable_folder(options.out_dir):
        parser.error(why)
    report = plot_directory(args.dir, options, args.figures)
    if report.runs == 0:
        if created:
            options.out_dir.rmdir()  # made only to check it can be written; nothing went into it
        for warning in report.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        print(
            f"error: no usable run under {args.dir} (a run dir holds episodes.csv and .hydra/config.yaml)",
            file=sys.stderr,
        )
        return 1
    _print_report(report, args.quiet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
