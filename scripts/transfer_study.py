#!/usr/bin/env python
"""The sim-to-real transfer study: each way of training, against the reality gap, then its figures.

For every algorithm (Deep PILCO, DQL), case (1v1, 1v2), gap level (``--gaps``: none, mild, strong) and seed,
as ``sim2real-train -m`` multiruns through Hydra's joblib launcher (``--jobs`` in parallel):

1. ``sim_<algo>``: trained on the simulator (``backend=sim``), the source of the transfers.
2. ``real_<algo>``: real only, trained on the twin with the gap (``backend=twin gap=<level>``).
3. ``finetune_<algo>``: the final agent of the same seed's sim run, trained further on the twin (Deep PILCO with
   ``algo.class_decay=0.5``: its own twin episodes outweigh the sim episodes it starts with).
4. ``zeroshot_<algo>``: that agent only tested on the twin (``transfer.mode=zero_shot``, as ``sim2real-eval``).

Every twin job draws its field from its own seed (``backend.gap.seed=${seed}``), so the seeds average over fields
as well as over learning. Then ``sim2real-plot <out>`` (``transfer.png``, the curves, ``transfer_summary.*``),
and one JSON line per case x algo x mode x gap on stdout (then one per paired test): the study's result.

Usage::

    .venv/bin/python scripts/transfer_study.py                          # the full study: 7 seeds
    .venv/bin/python scripts/transfer_study.py --seeds 1 --episodes 3   # a smoke test
    .venv/bin/python scripts/transfer_study.py --dry-run                # print the commands only
    .venv/bin/python scripts/transfer_study.py --summarize <out>        # the figures and summary of a finished study
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

TRAIN = [sys.executable, "-c", "from sim2real.apps.train import main; main()"]
ALGOS = ("pilco", "dqn")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=7, help="seeds per configuration (the paper: 7)")
    parser.add_argument("--episodes", type=int, help="training episodes of every run (overrides the four below)")
    parser.add_argument("--pilco-episodes", type=int, default=20, help="Deep PILCO on sim and real only")
    parser.add_argument("--pilco-finetune-episodes", type=int, default=10, help="Deep PILCO fine-tuning on the twin")
    parser.add_argument("--dqn-episodes", type=int, default=300, help="DQL on sim and real only")
    parser.add_argument("--dqn-finetune-episodes", type=int, default=100, help="DQL fine-tuning on the twin")
    parser.add_argument("--eval-episodes", type=int, default=10, help="test episodes after training (the paper: 10)")
    parser.add_argument("--gaps", default="none,mild,strong", help="gap presets of the twin (conf/gap/)")
    parser.add_argument("--cases", default="1v1,1v2", help="cases")
    parser.add_argument("--algos", default="pilco,dqn", help="algorithms")
    parser.add_argument("--target", default="twin", help="the backend transferred to (a simulated one)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel jobs (default 2)")
    parser.add_argument("--out", type=Path, help="study folder (default outputs/transfer/<date>_<time>)")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    parser.add_argument("--summarize", type=Path, metavar="OUT", help="only plot and summarise a finished study")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1 or args.eval_episodes < 1:
        parser.error("--seeds, --jobs and --eval-episodes must be at least 1")
    if unknown := set(args.algos.split(",")) - set(ALGOS):
        parser.error(f"--algos: unknown {sorted(unknown)}; choose from {','.join(ALGOS)}")
    if args.episodes is not None:
        if args.episodes < 1:
            parser.error("--episodes must be at least 1")
        args.pilco_episodes = args.pilco_finetune_episodes = args.dqn_episodes = args.dqn_finetune_episodes = (
            args.episodes
        )
    args.out = args.summarize or args.out or Path("outputs") / "transfer" / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    return args


def multirun(args: argparse.Namespace, stage: str, overrides: list[str]) -> list[str]:
    """A ``sim2real-train -m`` command writing its jobs to ``<out>/<stage>/<job>``."""
    return [
        *TRAIN,
        "-m",
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={args.jobs}",
        f"hydra.sweep.dir={args.out / stage}",
        "hydra.sweep.subdir=${hydra.job.num}_${algo.name}_${case.name}_gap-${backend.gap.name}_s${seed}",
        f"seed=range({args.seeds})",
        f"case={args.cases}",
        f"eval.episodes={args.eval_episodes}",
        "output.progress=false",
        *overrides,
    ]


def stage_commands(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """(stage, command) in the order they run: the sources first, then the three modes on the target."""
    algos = args.algos.split(",")
    episodes = {"pilco": args.pilco_episodes, "dqn": args.dqn_episodes}
    finetune = {"pilco": args.pilco_finetune_episodes, "dqn": args.dqn_finetune_episodes}
    #: fine-tune settings per algorithm: Deep PILCO lets newer observations outweigh the source's (README)
    finetune_extra = {"pilco": ["algo.class_decay=0.5"], "dqn": []}
    stages = [(f"sim_{a}", [f"algo={a}", "backend=sim", f"train.episodes={episodes[a]}"]) for a in algos]
    for algo in algos:
        twin = [f"algo={algo}", f"backend={args.target}", f"gap={args.gaps}", "backend.gap.seed=${seed}"]
        source = f"transfer.source={(args.out / f'sim_{algo}').resolve()}"
        stages += [
            (f"real_{algo}", [*twin, f"train.episodes={episodes[algo]}"]),
            (
                f"finetune_{algo}",
                [*twin, "transfer.mode=finetune", source, f"train.episodes={finetune[algo]}", *finetune_extra[algo]],
            ),
            (f"zeroshot_{algo}", [*twin, "transfer.mode=zero_shot", source]),
        ]
    return [(stage, multirun(args, stage, overrides)) for stage, overrides in stages]


def run_command(command: list[str], dry_run: bool, log: Path) -> int:
    """Run one command with its output to ``log``; return its exit status."""
    shown = ["sim2real-train", *command[len(TRAIN) :]] if command[: len(TRAIN)] == TRAIN else command
    print("$", shlex.join(shown), flush=True)
    if dry_run:
        return 0
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as handle:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        return subprocess.run(command, env=env, stdout=handle, stderr=subprocess.STDOUT, check=False).returncode


def summarize(out: Path) -> int:
    """``sim2real-plot <out>`` into ``<out>/plots`` and one JSON line per row of ``transfer_summary.csv``."""
    import pandas as pd

    from sim2real.apps.plot import main as plot_main

    plot = ["sim2real-plot", str(out), "--out", str(out / "plots"), "--formats", "png", "-q"]
    print("$", shlex.join(plot), flush=True)
    if plot_main(plot[1:]):
        return 1
    table, tests = out / "plots" / "transfer_summary.csv", out / "plots" / "transfer_tests.csv"
    if not table.is_file():
        print(f"no {table}: the study has no transfer runs yet", file=sys.stderr)
        return 1
    rows = pd.read_csv(table).to_dict(orient="records")
    rows += pd.read_csv(tests).to_dict(orient="records") if tests.is_file() else []
    for row in rows:  # the summary rows, then the paired tests (rows with a "comparison")
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        print(json.dumps(clean), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.summarize:
        return summarize(args.out)
    started_wall, started_cpu = time.perf_counter(), _children_cpu()
    failures = []
    for stage, command in stage_commands(args):
        stage_start = time.perf_counter()
        if run_command(command, args.dry_run, args.out / "logs" / f"{stage}.log"):
            failures.append(f"{stage} (log {args.out / 'logs' / f'{stage}.log'})")
        print(f"[{stage}] {time.perf_counter() - stage_start:.0f} s", flush=True)
    if not args.dry_run and summarize(args.out):
        failures.append("plots")
    wall, cpu = time.perf_counter() - started_wall, _children_cpu() - started_cpu
    timing = {
        "wall_s": round(wall, 1),
        "cpu_s": round(cpu, 1),
        "jobs": args.jobs,
        "seeds": args.seeds,
        "out": str(args.out),
    }
    print(json.dumps(timing))
    if failures:
        print(f"failed stages: {', '.join(failures)}", file=sys.stderr)
    return 1 if failures else 0


def _children_cpu() -> float:
    """CPU seconds (user + system) of this process and its finished children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


if __name__ == "__main__":
    sys.exit(main())
