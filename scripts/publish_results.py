#!/usr/bin/env python
"""Regenerate every published figure, CSV and results table from the runs of the two studies.

1. ``sim2real-plot <paper study> --out docs/figures`` (the paper's figures, ``runs.csv``, ``summary.csv``, ...);
2. ``sim2real-plot <transfer study> --out docs/figures/transfer`` (``transfer.png``, ``transfer_*.csv``, ...);
3. every generated table region of ``README.md`` and ``docs/**/*.md`` (``<!-- generated: NAME -->`` ...
   ``<!-- end generated -->``) rewritten from those CSVs (:mod:`sim2real.analysis.published`).

The prose around the tables is written by hand; ``tests/test_published_results.py`` checks that every table in
the pages matches the shipped CSVs and that the published p-values recompute from the per-seed outcomes.

Usage::

    .venv/bin/python scripts/publish_results.py --paper outputs/paper/<study> --transfer outputs/transfer/<study>
    .venv/bin/python scripts/publish_results.py --tables-only      # the pages' tables from the shipped CSVs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
FOLDERS = {"paper": FIGURES, "transfer": FIGURES / "transfer"}
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--paper", type=Path, help="the --out folder of scripts/reproduce_paper.py")
    parser.add_argument("--transfer", type=Path, help="the --out folder of scripts/transfer_study.py")
    parser.add_argument("--tables-only", action="store_true", help="only rewrite the pages' tables")
    args = parser.parse_args(argv)
    studies = {"paper": args.paper, "transfer": args.transfer}
    if not args.tables_only and not any(studies.values()):
        parser.error("give --paper and/or --transfer (study folders), or --tables-only")
    for key, study in studies.items():
        if study is not None and not study.is_dir():
            parser.error(f"--{key} {study}: not a folder")
    from sim2real.analysis.published import fill_page, regions
    from sim2real.apps.plot import main as plot_main

    for key, study in studies.items():
        if study is None or args.tables_only:
            continue
        figures = "transfer" if key == "transfer" else "curves,lr_sweep,test_rewards,sim_vs_real,trajectories,summary"
        command = [str(study), "--out", str(FOLDERS[key]), "--figures", figures, "-q"]
        print("$ sim2real-plot", " ".join(command), flush=True)
        if plot_main(command):
            return 1
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        if regions(text):
            page.write_text(fill_page(text, FOLDERS), encoding="utf-8")
            print(f"tables of {page.relative_to(ROOT)}: {', '.join(regions(text))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
