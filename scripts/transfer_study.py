#!/usr/bin/env python
"""The sim-to-real transfer study: each way of training, against the reality gap taken apart, then its figures.

For every algorithm (Deep PILCO, DQL), case (1v1, 1v2), gap level (``--gaps``: none, mild, strong, and the strong
preset one family at a time: map, sensing, localisation, navigation) and seed, as ``sim2real-train -m`` sweeps
through Hydra's joblib launcher (``--jobs`` in parallel), all run in this process so that the launcher's workers
import once for the whole study (:class:`sim2real.apps.study.Study`):

1. ``sim_<algo>``: trained on the simulator (``backend=sim``), the source of the transfers.
2. ``real_<algo>``: real only, trained on the twin with the gap (``backend=twin gap=<level>``).
3. ``realshort_<algo>``: real only with the fine-tune's number of twin episodes (the two meet at equal twin data).
4. ``finetune_<algo>``: the final agent of the same seed's sim run, trained further on the twin (Deep PILCO with
   ``algo.class_decay=0.5``: its own twin episodes outweigh the sim episodes it starts with).
5. ``zeroshot_<algo>``: that agent only tested on the twin (``transfer.mode=zero_shot``, as ``sim2real-eval``).

Every twin job draws its field from its own seed (``backend.gap.seed=${seed}``), so the seeds average over fields
as well as over learning, and the one-family presets of a seed draw the very components of its strong field.
Then ``sim2real-plot <out> --figures transfer,summary`` (``transfer.png``, ``transfer_paths.png``, ``transfer_*.csv``,
``transfer_summary.md``, ``summary.md``, ``runs.csv``) and one
JSON line per row of the transfer tables on stdout (``"table"``: summary, detection or tests), then the timing
(wall and CPU seconds of this process and its workers; per stage in ``<out>/study_timing.jsonl``).

Usage::

    .venv/bin/python scripts/transfer_study.py                          # the full study: 7 seeds, 7 gap levels
    .venv/bin/python scripts/transfer_study.py --smoke                  # a smoke test: --seeds 1 --episodes 3
    .venv/bin/python scripts/transfer_study.py --gaps none,strong_map --algos pilco   # a part of it
    .venv/bin/python scripts/transfer_study.py --dry-run                # print the commands only
    .venv/bin/python scripts/transfer_study.py --summarize <out>        # the figures and tables of a finished study

Every bad input (an unknown gap preset, case or algorithm, a backend that is not simulated, a count below 1, an
output folder that is a file) stops with exit status 2 and a message naming it, before anything runs.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from datetime import datetime
from pathlib import Path

ALGOS = ("pilco", "dqn")
GAPS = "none,mild,strong,strong_map,strong_sensing,strong_localisation,strong_navigation"
#: fine-tune settings per algorithm: Deep PILCO lets newer observations outweigh the source's (chosen on seeds 0-6)
FINETUNE_EXTRA = {"pilco": ["algo.class_decay=0.5"], "dqn": []}


def _names(parser: argparse.ArgumentParser, option: str, text: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not text.strip() or any(not n for n in names):
        parser.error(f"{option} {text!r}: give a comma list of names without empty entries")
    if len(set(names)) != len(names):
        parser.error(f"{option} {text!r}: a name is given twice")
    return names


def _check_presets(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Every gap, case and target backend must be a packaged preset; the target must be simulated; every gap
    preset must pass the gap's own checks."""
    from sim2real.core.errors import ConfigError
    from sim2real.experiment.config.presets import build_params, preset
    from sim2real.robots.gap_params import GapParams

    for option, group, names in (("--gaps", "gap", args.gaps), ("--cases", "case", args.cases)):
        for name in names:
            try:
                values = preset(group, name)
                if group == "gap":
                    build_params(GapParams, values, "backend.gap")
            except ConfigError as err:
                parser.error(f"{option}: {err}")
    try:
        backend = preset("backend", args.target)
    except ConfigError as err:
        parser.error(f"--target: {err}")
    if "gap" not in backend:
        parser.error(f"--target {args.target}: not a simulated backend (it has no reality gap); use twin or sim")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=7, help="seeds per configuration (the paper: 7)")
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed (seeds first .. first + N - 1)")
    parser.add_argument("--episodes", type=int, help="training episodes of every run (overrides the four below)")
    parser.add_argument("--pilco-episodes", type=int, default=20, help="Deep PILCO on sim and real only")
    parser.add_argument("--pilco-finetune-episodes", type=int, default=10, help="Deep PILCO fine-tuning on the twin")
    parser.add_argument("--dqn-episodes", type=int, default=300, help="DQL on sim and real only")
    parser.add_argument("--dqn-finetune-episodes", type=int, default=100, help="DQL fine-tuning on the twin")
    parser.add_argument("--eval-episodes", type=int, default=10, help="test episodes after training (the paper: 10)")
    parser.add_argument("--gaps", default=GAPS, help=f"gap presets of the twin (conf/gap/; default {GAPS})")
    parser.add_argument("--cases", default="1v1,1v2", help="cases")
    parser.add_argument("--algos", default="pilco,dqn", help="algorithms")
    parser.add_argument("--target", default="twin", help="the backend transferred to (a simulated one)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel jobs (default 2)")
    parser.add_argument("--smoke", action="store_true", help="a smoke test: --seeds 1 --episodes 3")
    parser.add_argument("--out", type=Path, help="study folder (default outputs/transfer/<date>_<time>)")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    parser.add_argument("--summarize", type=Path, metavar="OUT", help="only plot and summarise a finished study")
    args = parser.parse_args(argv)
    if args.smoke:
        args.seeds, args.episodes = 1, 3
    for option in ("seeds", "jobs", "eval_episodes", "pilco_episodes", "pilco_finetune_episodes", "dqn_episodes",
                   "dqn_finetune_episodes"):  # fmt: skip
        if getattr(args, option) < 1:
            parser.error(f"--{option.replace('_', '-')} = {getattr(args, option)} must be at least 1")
    if args.first_seed < 0 or args.first_seed + args.seeds > 2**32:
        parser.error(f"--first-seed = {args.first_seed}: seeds must lie in 0 .. 2**32 - 1")
    if args.episodes is not None:
        if args.episodes < 1:
            parser.error(f"--episodes = {args.episodes} must be at least 1")
        args.pilco_episodes = args.pilco_finetune_episodes = args.dqn_episodes = args.dqn_finetune_episodes = (
            args.episodes
        )
    args.gaps, args.cases = _names(parser, "--gaps", args.gaps), _names(parser, "--cases", args.cases)
    args.algos = _names(parser, "--algos", args.algos)
    if unknown := [a for a in args.algos if a not in ALGOS]:
        parser.error(f"--algos: unknown {unknown}; choose from {','.join(ALGOS)}")
    if args.summarize is not None and not args.summarize.is_dir():
        parser.error(f"--summarize {args.summarize}: not a folder (give the --out folder of a study)")
    args.out = args.summarize or args.out or Path("outputs") / "transfer" / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out {args.out} is a file, not a folder")
    if not args.summarize:
        _check_presets(parser, args)
    return args


def common_overrides(args: argparse.Namespace) -> list[str]:
    """What every stage's sweep shares: the job dir names, seeds, cases, tests, no progress bars."""
    return [
        "hydra.sweep.subdir=${hydra.job.num}_${algo.name}_${case.name}_gap-${backend.gap.name}_s${seed}",
        f"seed=range({args.first_seed},{args.first_seed + args.seeds})",
        f"case={','.join(args.cases)}",
        f"eval.episodes={args.eval_episodes}",
        "output.progress=false",
    ]


def stage_overrides(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """(stage, its sweep's overrides) in the order they run: the sources first, then the modes on the target."""
    episodes = {"pilco": args.pilco_episodes, "dqn": args.dqn_episodes}
    finetune = {"pilco": args.pilco_finetune_episodes, "dqn": args.dqn_finetune_episodes}
    stages = [(f"sim_{a}", [f"algo={a}", "backend=sim", f"train.episodes={episodes[a]}"]) for a in args.algos]
    for algo in args.algos:
        twin = [f"algo={algo}", f"backend={args.target}", f"gap={','.join(args.gaps)}", "backend.gap.seed=${seed}"]
        source = f"transfer.source={(args.out / f'sim_{algo}').resolve()}"
        stages.append((f"real_{algo}", [*twin, f"train.episodes={episodes[algo]}"]))
        if finetune[algo] != episodes[algo]:  # real only at the fine-tune's budget: equal twin episodes
            stages.append((f"realshort_{algo}", [*twin, f"train.episodes={finetune[algo]}"]))
        tuned = [*twin, "transfer.mode=finetune", source, f"train.episodes={finetune[algo]}", *FINETUNE_EXTRA[algo]]
        stages += [(f"finetune_{algo}", tuned), (f"zeroshot_{algo}", [*twin, "transfer.mode=zero_shot", source])]
    return [(stage, [*common_overrides(args), *overrides]) for stage, overrides in stages]


def summarize(out: Path) -> int:
    """``sim2real-plot <out> --figures transfer,summary`` into ``<out>/plots`` (the other figures: run
    ``sim2real-plot`` on the study yourself) and one JSON line per row of the transfer tables."""
    import pandas as pd

    from sim2real.apps.plot import main as plot_main

    plot = ["sim2real-plot", str(out), "--out", str(out / "plots"), "--figures", "transfer,summary", "-q"]
    print("$", shlex.join(plot), flush=True)
    if plot_main(plot[1:]):
        return 1
    tables = {name: out / "plots" / f"transfer_{name}.csv" for name in ("summary", "detection", "tests")}
    if not tables["summary"].is_file():
        print(f"no {tables['summary']}: the study has no transfer runs yet", file=sys.stderr)
        return 1
    for name, path in tables.items():
        for row in pd.read_csv(path).to_dict(orient="records"):
            clean = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
            print(json.dumps({"table": name, **clean}), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.summarize:
        return summarize(args.out)
    from sim2real.apps.study import Study

    study = Study(out=args.out, jobs=args.jobs, dry_run=args.dry_run)  # one process: its workers stay warm
    try:
        failures = [stage for stage, overrides in stage_overrides(args) if study.stage(stage, overrides)]
    finally:
        study.close()
    if not args.dry_run and study.step("plots", lambda: summarize(args.out)):
        failures.append("plots")
    total = study.total()
    if not args.dry_run:
        print(f"study timing: {study.write_timing()}")
    timing = {"wall_s": round(total.wall_s, 1), "cpu_s": round(total.cpu_s, 1), "jobs": args.jobs, "seeds": args.seeds,
              "first_seed": args.first_seed, "gaps": args.gaps, "out": str(args.out)}  # fmt: skip
    print(json.dumps(timing))
    if failures:
        print(f"failed stages: {', '.join(failures)}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
