"""Throughput of one small sweep through a Hydra launcher: joblib, submitit's local executor or a local Ray.

Runs ``sim2real-train -m hydra/launcher=<preset> algo=<algo> 'seed=range(N)' train.episodes=E eval.episodes=0``
with this interpreter (so ``--launcher ray`` needs the venv with the ``ray`` extra: ``make scale-ray``), checks that
every job finished all its episodes, and prints one JSON line: wall seconds, CPU seconds of the waited-for child
processes (Ray's own worker processes are not children and are not counted), jobs and episodes per minute.

``--compare DIR [DIR ...]`` instead checks that sweeps written by different launchers hold the same rows for the
same seeds (all columns but the measured ``compute_s`` and ``wall_s``): where a job runs does not change it.

    python scripts/bench_launchers.py --launcher joblib --seeds 8 --episodes 100
    python scripts/bench_launchers.py --compare outputs/bench_launchers/joblib outputs/bench_launchers/ray
    python scripts/bench_launchers.py --launcher submitit --seeds 2 --dry-run     # check, print the command, stop

Exit status: 0 done (and, with ``--compare``, the rows are identical), 1 the sweeps' rows differ or a sweep failed,
2 bad arguments (a ``--compare`` folder that holds no sweep jobs included).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from sim2real.experiment.config.schema import packaged_options

LAUNCHERS = {
    "basic": [],
    "joblib": ["hydra/launcher=joblib"],
    "submitit": ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=60"],
    "ray": ["hydra/launcher=ray_local"],
}
TIMED = ["compute_s", "wall_s"]
PROG = "bench_launchers.py"


def sweep_command(*, launcher: str, jobs: int, algo: str, seeds: int, episodes: int, out: Path) -> list[str]:
    # submitit's local executor starts every job at once (it has no parallelism setting)
    parallel = {"joblib": [f"hydra.launcher.n_jobs={jobs}"], "ray": [f"hydra.launcher.ray.init.num_cpus={jobs}"]}
    return [
        sys.executable, "-c", "from sim2real.apps.train import main; main()", "-m",
        *LAUNCHERS[launcher], *parallel.get(launcher, []),
        f"algo={algo}", f"seed=range({seeds})", f"train.episodes={episodes}", "eval.episodes=0",
        "output.progress=false", f"hydra.sweep.dir={out}",
    ]  # fmt: skip


def job_rows(sweep: Path) -> dict[str, pd.DataFrame]:
    """Seed label -> episodes.csv without the measured clocks, for every job dir of a sweep."""
    out = {}
    for episodes in sorted(sweep.glob("*/episodes.csv")):
        table = pd.read_csv(episodes)
        out[f"s{int(table['seed'].iloc[0])}"] = table.drop(columns=TIMED)
    return out


def run(args: argparse.Namespace) -> dict:
    out = Path(args.out) / args.launcher
    shutil.rmtree(out, ignore_errors=True)
    command = sweep_command(
        launcher=args.launcher, jobs=args.jobs, algo=args.algo, seeds=args.seeds, episodes=args.episodes, out=out
    )
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "NUMBA_DISABLE_JIT": "1"}
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    try:
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        sys.exit(f"{args.launcher}: the sweep did not finish within --timeout {args.timeout} s (see {out})")
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{args.launcher}: the sweep failed (exit {done.returncode}):\n{done.stderr[-3000:]}")
    rows = job_rows(out)
    finished = sum(len(t) == args.episodes for t in rows.values())
    if finished != args.seeds:
        sys.exit(f"{args.launcher}: {finished} of {args.seeds} jobs finished all {args.episodes} episodes in {out}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "launcher": args.launcher,
        "jobs_in_parallel": args.seeds if args.launcher == "submitit" else 1 if args.launcher == "basic" else args.jobs,
        "algo": args.algo,
        "seeds": args.seeds,
        "episodes": args.episodes,
        "wall_s": round(wall, 2),
        "child_cpu_s": round(cpu, 2),
        "jobs_per_min": round(60 * args.seeds / wall, 2),
        "episodes_per_min": round(60 * args.seeds * args.episodes / wall, 1),
        "sweep_dir": str(out),
    }


def compare(dirs: list[str]) -> dict:
    tables = {d: job_rows(Path(d)) for d in dirs}
    reference_dir, reference = next(iter(tables.items()))
    for directory, rows in tables.items():
        if rows.keys() != reference.keys():
            print(
                f"{PROG}: {directory} has jobs {sorted(rows)}, {reference_dir} has {sorted(reference)}", file=sys.stderr
            )
            sys.exit(1)
        for seed, table in rows.items():
            try:
                pd.testing.assert_frame_equal(table, reference[seed], obj=f"{directory} {seed}")
            except AssertionError as differ:
                sys.exit(f"{PROG}: the rows differ: {' '.join(str(differ).split())[:500]}")
    return {"identical_rows": True, "sweeps": dirs, "jobs": len(reference)}


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--launcher", choices=sorted(LAUNCHERS), default="joblib")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="jobs at once (default: every core)")
    parser.add_argument("--algo", default="dqn")
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--out", default="outputs/bench_launchers")
    parser.add_argument("--timeout", type=float, default=1800, help="s for the whole sweep")
    parser.add_argument("--compare", nargs="+", metavar="DIR", help="check that these sweeps hold the same rows")
    parser.add_argument("--dry-run", action="store_true", help="check the arguments, print what would run, stop")
    args = parser.parse_args(argv)
    for name in ("jobs", "seeds", "episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} {getattr(args, name)}: at least 1")
    if args.algo not in packaged_options("algo"):
        parser.error(f"--algo {args.algo}: not one of the algo presets {packaged_options('algo')}")
    if not 0 < args.timeout < float("inf"):
        parser.error(f"--timeout {args.timeout}: seconds, positive")
    if args.compare is not None:
        if len(args.compare) < 2:
            parser.error("--compare needs two or more sweep dirs")
        if empty := [d for d in args.compare if not job_rows(Path(d))]:
            where = "does not exist" if not Path(empty[0]).exists() else "holds no sweep jobs (no */episodes.csv)"
            parser.error(f"--compare: {empty[0]} {where}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    if args.dry_run:
        plan = {"compare": args.compare} if args.compare else {"command": sweep_command(
            launcher=args.launcher, jobs=args.jobs, algo=args.algo, seeds=args.seeds, episodes=args.episodes,
            out=Path(args.out) / args.launcher)}  # fmt: skip
        print(json.dumps(plan))
        return
    print(json.dumps(compare(args.compare) if args.compare else run(args)))


if __name__ == "__main__":
    main()
