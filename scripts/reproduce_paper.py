#!/usr/bin/env python
"""The paper's whole study on the simulator in one command, then its figures.

Stages (each a ``sim2real-train -m`` multirun through Hydra's joblib launcher, parallel over ``--jobs`` cores):

1. Deep PILCO: cases 1v1, 1v2 x backends sim, twin x ``--seeds`` seeds.
2. DQL (and the random-policy floor): the same grid; plus the DQL learning-rate sweep on case 1v2 (the paper's
   Fig. 8: 0.001, 0.01, 0.1; the preset's own learning rate comes from stage 2's main grid).
3. Sim-then-twin: Deep PILCO on 1v2 twin warm-started from each seed's 1v2 sim run (``algo.init_from``).
4. ``sim2real-plot`` on the study folder.

Usage::

    .venv/bin/python scripts/reproduce_paper.py                       # the full study (hours on 2 cores)
    .venv/bin/python scripts/reproduce_paper.py --seeds 2 --episodes 5  # a smoke test (minutes)
    .venv/bin/python scripts/reproduce_paper.py --dry-run               # print the commands only

Everything goes to ``--out`` (default ``outputs/paper/<date>_<time>``); the figures to ``<out>/plots``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

TRAIN = [sys.executable, "-c", "from sim2real.apps.train import main; main()"]
PAPER_LEARNING_RATES = (0.001, 0.01, 0.1)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=7, help="seeds per configuration (paper: 7)")
    parser.add_argument("--episodes", type=int, help="training episodes of every run (overrides the two below)")
    parser.add_argument("--dqn-episodes", type=int, default=400, help="DQL / random training episodes (paper: 400)")
    parser.add_argument("--pilco-episodes", type=int, default=40, help="Deep PILCO training episodes")
    parser.add_argument("--warm-episodes", type=int, help="episodes of the warm-started run (default: Deep PILCO's)")
    parser.add_argument("--eval-episodes", type=int, default=10, help="test episodes after training (paper: 10)")
    parser.add_argument("--sweep-backend", default="twin", help="backend of the lr sweep (paper: real robot)")
    parser.add_argument("--no-random", action="store_true", help="leave out the random-policy baseline")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel jobs (default: all cores)")
    parser.add_argument("--out", type=Path, help="study folder (default outputs/paper/<date>_<time>)")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be at least 1")
    if args.episodes is not None:
        args.dqn_episodes = args.pilco_episodes = args.episodes
    args.warm_episodes = args.warm_episodes or args.pilco_episodes
    args.out = args.out or Path("outputs") / "paper" / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    return args


def multirun(args: argparse.Namespace, stage: str, overrides: list[str]) -> list[str]:
    """A ``sim2real-train -m`` command writing its jobs to ``<out>/<stage>/<job>``."""
    return [
        *TRAIN,
        "-m",
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={args.jobs}",
        f"hydra.sweep.dir={args.out / stage}",
        f"seed=range({args.seeds})",
        f"eval.episodes={args.eval_episodes}",
        "output.progress=false",
        *overrides,
    ]


def dqn_sweep_rates() -> list[float]:
    """The paper's learning rates except the DQL preset's own (its runs are in the main grid already)."""
    from sim2real.experiment.config.presets import preset

    default = float(preset("algo", "dqn")["lr"])
    return [lr for lr in PAPER_LEARNING_RATES if abs(lr - default) > 1e-12]


def stage_commands(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """(stage name, command) of stages 1 and 2."""
    grid = ["case=1v1,1v2", "backend=sim,twin"]
    algos = "dqn" if args.no_random else "dqn,random"
    commands = [
        ("pilco", multirun(args, "pilco", ["algo=pilco", *grid, f"train.episodes={args.pilco_episodes}"])),
        ("dqn", multirun(args, "dqn", [f"algo={algos}", *grid, f"train.episodes={args.dqn_episodes}"])),
    ]
    rates = ",".join(f"{lr:g}" for lr in dqn_sweep_rates())
    sweep = ["algo=dqn", f"algo.lr={rates}", "case=1v2", f"backend={args.sweep_backend}"]
    commands.append(("dqn_lr_sweep", multirun(args, "dqn_lr_sweep", [*sweep, f"train.episodes={args.dqn_episodes}"])))
    return commands


def warm_commands(args: argparse.Namespace) -> list[list[str]]:
    """One Deep PILCO 1v2 twin run per seed, warm-started from that seed's 1v2 sim run of stage 1."""
    commands = []
    for seed in range(args.seeds):
        sources = sorted((args.out / "pilco").glob(f"*_pilco_1v2_sim_s{seed}"))
        source = sources[0] if sources else args.out / "pilco" / f"<the 1v2 sim run of seed {seed}>"
        commands.append(
            [
                *TRAIN,
                "algo=pilco",
                "case=1v2",
                "backend=twin",
                f"seed={seed}",
                f"algo.init_from={source.resolve()}",
                f"train.episodes={args.warm_episodes}",
                f"eval.episodes={args.eval_episodes}",
                "output.progress=false",
                f"hydra.run.dir={args.out / 'pilco_warm' / f'pilco_1v2_twin_warm_s{seed}'}",
            ]
        )
    return commands


def run_command(command: list[str], dry_run: bool, log: Path | None = None) -> int:
    """Run one command (its output to ``log`` when given); return its exit status."""
    shown = ["sim2real-train", *command[len(TRAIN) :]] if command[: len(TRAIN)] == TRAIN else command
    print("$", shlex.join(shown), flush=True)
    if dry_run:
        return 0
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if log is None:
        return subprocess.run(command, env=env, check=False).returncode
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as handle:
        return subprocess.run(command, env=env, stdout=handle, stderr=subprocess.STDOUT, check=False).returncode


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    started = time.perf_counter()
    failures: list[str] = []
    for stage, command in stage_commands(args):
        stage_start = time.perf_counter()
        if run_command(command, args.dry_run):
            failures.append(stage)
        print(f"[{stage}] {time.perf_counter() - stage_start:.0f} s", flush=True)
    stage_start = time.perf_counter()
    warm = warm_commands(args)
    logs = [args.out / "pilco_warm" / f"train_s{seed}.log" for seed in range(len(warm))]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        codes = list(
            pool.map(
                lambda pair: run_command(*pair), [(c, args.dry_run, log) for c, log in zip(warm, logs, strict=True)]
            )
        )
    failures += [f"pilco_warm seed {s} (log {logs[s]})" for s, code in enumerate(codes) if code]
    print(f"[pilco_warm] {time.perf_counter() - stage_start:.0f} s")
    plot = ["sim2real-plot", str(args.out), "--out", str(args.out / "plots"), "--formats", "png,pdf"]
    print("$", shlex.join(plot))
    if not args.dry_run:
        from sim2real.apps.plot import main as plot_main

        if plot_main(plot[1:]):
            failures.append("plots")
    total = time.perf_counter() - started
    print(f"total time: {total:.0f} s ({total / 60:.1f} min) on {args.jobs} job(s); study in {args.out}")
    if failures:
        print(f"failed stages: {', '.join(failures)}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
