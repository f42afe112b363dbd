"""Benchmark Deep PILCO on Gymnasium tasks: Pendulum-v1, CartPole-v1, the cart-pole swing-up, or any ``task=``.

Usage::

    .venv/bin/python scripts/bench_pilco_gym.py --seeds 3 --jobs 1                    # the three built-in tasks
    .venv/bin/python scripts/bench_pilco_gym.py --tasks pendulum --seeds 0-9 --set particles=50
    .venv/bin/python scripts/bench_pilco_gym.py --tasks mytask --config-dir my_conf --preset pilco_control \\
        --episodes 10 --threshold 90                                                  # a task of your own

Every run is the run ``sim2real-train task=<task> algo=<preset> seed=<seed> train.episodes=<episodes>
eval.episodes=<eval episodes>`` makes: the same composed config (``--config-dir`` is added to Hydra's search path
as ``sim2real-train --config-dir`` does; ``--set key=value`` is ``algo.key=value``, ``--override`` any other
override), the same seeding and env, every episode through the runner's own loop (``run_episode``).

Per task and seed:

- ``runner_test``: the returns of the runner's own test, the ``eval.episodes`` greedy episodes after training that
  ``sim2real-train`` writes to episodes.csv as ``phase = test`` (the same env, its starts drawn on from the run's
  seed). **The targets are measured on this.** ``runner_test_mean`` / ``runner_test_min`` over them.
- ``fixed_test_returns``: after every learning episode, the greedy policy's mean return over ``--fixed-starts``
  fixed starts (``reset(seed=10_000 + i)`` of a separate env, the same starts for every seed and episode): the
  learning curve. It does not touch the training env, the agent or any generator, so the run stays the one
  ``sim2real-train`` makes.
- ``episodes_to_threshold``: the 1-based training episode after which ``fixed_test_returns`` first reaches the
  task's threshold (null: never). Thresholds: Pendulum -200, CartPole 500, else ``--threshold``, else the env's
  registered ``reward_threshold``.
- Tasks with a success test of their own (the swing-up: :func:`sim2real.envs.swingup.solved`, the pole kept
  upright over the last second): ``fixed_test_solved`` (the fraction of the fixed starts solved after every
  learning episode), ``episodes_to_solved`` (the first episode after which every fixed start is solved),
  ``train_solved`` (which training episodes were solved themselves, as the PILCO papers count trials) and
  ``runner_test_solved`` (how many runner tests were).
- ``cpu_s`` / ``compute_s``: CPU and wall seconds of the agent's calls (acting, the model fit, the policy search)
  per learning episode, the runner's ``compute_s``; the summary gives their medians. A compile happens in the
  set-up before the first episode, as in the runner (``compile_s``, ``compile_cpu_s``, ``compile_cache``), never
  inside an episode's clocks.

The last stdout line is one JSON object: per task its seeds' figures (lists in seed order) and the summary.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: the built-in tasks: training episodes, the return to reach, the Deep PILCO preset, a success test of episodes
TASKS: dict[str, dict[str, Any]] = {
    "pendulum": {"episodes": 20, "threshold": -200.0, "preset": "pilco_control"},
    "cartpole": {"episodes": 10, "threshold": 500.0, "preset": "pilco_balance"},
    "cartpole_swingup": {
        "episodes": 15,
        "threshold": None,
        "preset": "pilco_swingup",
        "solved": "sim2real.envs.swingup:solved",
    },
}
DEFAULT_TASKS = ",".join(TASKS)
FIXED_START_SEED = 10_000


def parse_seeds(text: str, first: int = 0) -> list[int]:
    """``"3"`` = 3 seeds from ``first``; ``"0-9"`` a range; ``"3,5,8"`` a list."""
    if "-" in text:
        low, _, high = text.partition("-")
        return list(range(int(low), int(high) + 1))
    if "," in text:
        return [int(s) for s in text.split(",")]
    return list(range(first, first + int(text)))


def per_task(values: Sequence[str], task: str, default: Any) -> Any:
    """The value for ``task`` from ``--episodes 10`` (every task) / ``--episodes pendulum=20`` (one task) items."""
    chosen = default
    for item in values:
        name, sep, value = item.rpartition("=")
        if not sep or name == task:
            chosen = yaml.safe_load(value)
    return chosen


def compose_run(
    *, task: str, preset: str, seed: int, episodes: int, eval_episodes: int, algo: dict, overrides: list, config_dir
):
    """The config ``sim2real-train`` composes for these values."""
    from hydra import compose, initialize_config_module

    from sim2real.experiment.config.schema import register_configs

    register_configs()
    args = [
        f"task={task}",
        f"algo={preset}",
        f"seed={seed}",
        f"train.episodes={episodes}",
        f"eval.episodes={eval_episodes}",
        "output.progress=false",
        *(f"algo.{k}={json.dumps(v)}" for k, v in algo.items()),
        *overrides,
    ]
    if config_dir:
        args.append(f"hydra.searchpath=[file://{Path(config_dir).resolve()}]")
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        return compose("config", overrides=args)


def load_function(path: str | None) -> Callable[[list[float]], bool] | None:
    """``"module:function"`` -> the function (None stays None)."""
    if path is None:
        return None
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def episode_rewards(env, agent, *, seed: int | None, learn: bool = False):
    """One episode through the runner's loop; (result, per-step rewards)."""
    from sim2real.experiment.runner.episode import run_episode

    rewards: list[float] = []
    result = run_episode(env, agent, learn=learn, seed=seed, on_step=lambda row: rewards.append(row["reward"]))
    return result, rewards


def fixed_tests(env, agent, starts: int, solved) -> tuple[float, float | None]:
    """Mean return of ``agent``'s greedy episodes from the fixed starts, and the fraction solved (None: no test)."""
    returns, wins = [], []
    for i in range(starts):
        result, rewards = episode_rewards(env, agent, seed=FIXED_START_SEED + i)
        returns.append(result.reward)
        if solved is not None:
            wins.append(bool(solved(rewards)))
    return float(np.mean(returns)), (float(np.mean(wins)) if solved is not None else None)


def run_task(job: dict[str, Any]) -> dict[str, Any]:
    """One seed of one task, as sim2real-train runs it (module docstring); returns its record."""
    import gymnasium as gym

    from sim2real.agents.base import prepare_agent
    from sim2real.agents.random_agent import RandomAgent
    from sim2real.envs.gym_task import make_task_env
    from sim2real.experiment.factory import build_run, validate

    cfg = compose_run(
        task=job["task"],
        preset=job["preset"],
        seed=job["seed"],
        episodes=job["episodes"],
        eval_episodes=job["eval_episodes"],
        algo=job["algo"],
        overrides=job["overrides"],
        config_dir=job["config_dir"],
    )
    solved = load_function(job["solved"])
    with tempfile.TemporaryDirectory() as tmp:  # build_run writes nothing for a Gymnasium task; kept apart anyway
        spec, env, agent = build_run(cfg, Path(tmp))
    preparation = prepare_agent(agent)  # the runner's set-up (compiling), before the first episode
    task_params = validate(cfg).task
    test_env = make_task_env(task_params)  # the fixed starts: a separate env, never the training env
    space = test_env.action_space
    if not isinstance(space, gym.spaces.Discrete | gym.spaces.Box):
        raise TypeError(f"{job['task']}: a random policy needs a Discrete or Box action space, not {space}")
    random_return, _ = fixed_tests(test_env, RandomAgent(space, job["seed"]), job["fixed_starts"], None)
    record: dict[str, Any] = {
        "task": job["task"],
        "seed": job["seed"],
        "env": task_params.env_id,
        "train_returns": [],
        "train_solved": [],
        "fixed_test_returns": [],
        "fixed_test_solved": [],
        "compute_s": [],
        "cpu_s": [],
        "compile_s": preparation.compile_s,
        "compile_cpu_s": round(preparation.compile_cpu_s, 2),
        "compile_cache": preparation.compile_cache,
        "random_return": round(random_return, 1),
    }
    first_learning = None
    for episode in range(spec.train_episodes):  # the runner's loop: the run's seed on the first reset only
        result, rewards = episode_rewards(env, agent, seed=spec.seed if episode == 0 else None, learn=True)
        record["train_returns"].append(round(result.reward, 2))
        if solved is not None:
            record["train_solved"].append(bool(solved(rewards)))
        info = result.diagnostics
        if not info.get("learned"):
            continue
        first_learning = episode if first_learning is None else first_learning
        record["compile_s"] += float(info.get("compile_s", 0.0))
        record["compute_s"].append(round(result.compute_s, 3))
        record["cpu_s"].append(round(result.compute_cpu_s, 3))
        mean, wins = fixed_tests(test_env, agent, job["fixed_starts"], solved)
        record["fixed_test_returns"].append(round(mean, 1))
        if wins is not None:
            record["fixed_test_solved"].append(wins)
    tests = [episode_rewards(env, agent, seed=None) for _ in range(spec.eval_episodes)]  # the runner's own test
    record["runner_test"] = [round(result.reward, 1) for result, _ in tests]
    if solved is not None:
        record["runner_test_solved"] = sum(bool(solved(rewards)) for _, rewards in tests)
    record["runner_test_mean"] = round(float(np.mean(record["runner_test"])), 1) if tests else None
    record["runner_test_min"] = min(record["runner_test"]) if tests else None
    offset = (first_learning or 0) + 1  # fixed test i follows training episode first_learning + i (1-based)
    threshold = job["threshold"]
    hits = [i for i, r in enumerate(record["fixed_test_returns"]) if threshold is not None and r >= threshold]
    record["episodes_to_threshold"] = hits[0] + offset if hits else None
    wins_at = [i for i, w in enumerate(record["fixed_test_solved"]) if w >= 1.0]
    record["episodes_to_solved"] = wins_at[0] + offset if wins_at else None
    record["compile_s"] = round(record["compile_s"], 2)
    env.close()
    test_env.close()
    return record


def _job(job: dict[str, Any]) -> dict[str, Any]:
    try:
        return run_task(job)
    except Exception as err:  # one failed run must not lose the others
        return {"task": job["task"], "seed": job["seed"], "error": repr(err)}


def summarise(results: list[dict[str, Any]], jobs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per task: every seed's figures (in seed order) and the medians."""
    summary: dict[str, Any] = {}
    for task in dict.fromkeys(job["task"] for job in jobs):
        spec = next(job for job in jobs if job["task"] == task)
        runs = [r for r in results if r["task"] == task and "error" not in r]
        compute = [c for r in runs for c in r["compute_s"]]
        cpu = [c for r in runs for c in r["cpu_s"]]
        threshold = spec["threshold"]
        entry: dict[str, Any] = {
            "env": runs[0]["env"] if runs else None,
            "preset": spec["preset"],
            "episodes": spec["episodes"],
            "seeds": [r["seed"] for r in runs],
            "threshold": threshold,
            "runner_test_mean": [r["runner_test_mean"] for r in runs],
            "runner_test_min": [r["runner_test_min"] for r in runs],
            "seeds_runner_test_at_threshold": (
                sum(r["runner_test_mean"] is not None and r["runner_test_mean"] >= threshold for r in runs)
                if threshold is not None
                else None
            ),
            "test_return_final": [r["fixed_test_returns"][-1] if r["fixed_test_returns"] else None for r in runs],
            "episodes_to_threshold": [r["episodes_to_threshold"] for r in runs],
            "seeds_reaching_threshold": sum(r["episodes_to_threshold"] is not None for r in runs),
            "random_return": round(statistics.mean(r["random_return"] for r in runs), 1) if runs else None,
            "compute_s_per_episode_median": round(statistics.median(compute), 3) if compute else None,
            "cpu_s_per_episode_median": round(statistics.median(cpu), 3) if cpu else None,
            "compile_s": [r["compile_s"] for r in runs],
        }
        if spec["solved"]:
            entry["episodes_to_solved"] = [r["episodes_to_solved"] for r in runs]
            entry["first_solved_train_episode"] = [
                next((i + 1 for i, s in enumerate(r["train_solved"]) if s), None) for r in runs
            ]
            entry["runner_test_solved"] = [r["runner_test_solved"] for r in runs]
        summary[task] = entry
    summary["errors"] = [f"{r['task']} seed {r['seed']}: {r['error'][-300:]}" for r in results if "error" in r]
    return summary


def check_job(job: dict[str, Any]) -> None:
    """Compose and validate the job's config as sim2real-train would (the message names the key), and its numbers.

    Raises:
        ValueError: a bad value, naming it.
    """
    from sim2real.experiment.factory import validate

    if job["episodes"] < 1:
        raise ValueError(f"{job['task']}: --episodes = {job['episodes']} must be >= 1")
    if job["threshold"] is not None and not math.isfinite(job["threshold"]):
        raise ValueError(f"{job['task']}: --threshold = {job['threshold']} must be a finite number")
    try:
        cfg = compose_run(
            task=job["task"], preset=job["preset"], seed=job["seed"], episodes=job["episodes"],
            eval_episodes=job["eval_episodes"], algo=job["algo"], overrides=job["overrides"],
            config_dir=job["config_dir"],
        )  # fmt: skip
    except Exception as err:  # Hydra's own errors: an unknown task or preset, a bad override
        lines = str(err).splitlines()
        options = [line.strip() for line in lines if line.startswith("\t") and "provider=" not in line]
        hint = f" (available: {', '.join(options)})" if options else ""
        raise ValueError(f"{job['task']}: {lines[0] if lines else repr(err)}{hint}") from err
    sections = validate(cfg)
    if sections.task.is_arena:
        raise ValueError(f"{job['task']}: the arena has its own benchmark, scripts/bench_pilco.py")
    if sections.algo.name != "pilco":
        raise ValueError(f"{job['task']}: --preset {job['preset']} is not a Deep PILCO preset (algo.name = pilco)")


def make_jobs(args: argparse.Namespace) -> list[dict[str, Any]]:
    """One job per task and seed, each checked (:func:`check_job`)."""
    import gymnasium as gym

    algo = {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in args.set)}
    seeds = parse_seeds(args.seeds, args.first_seed)
    jobs = []
    for task in [t for t in args.tasks.split(",") if t]:
        spec = TASKS.get(task, {"episodes": 10, "threshold": None, "preset": "pilco_control"})
        base = {
            "task": task,
            "seed": seeds[0],
            "episodes": int(per_task(args.episodes, task, spec["episodes"])),
            "preset": str(per_task(args.preset, task, spec["preset"])),
            "threshold": per_task(args.threshold, task, spec["threshold"]),
            "solved": spec.get("solved"),
            "eval_episodes": args.eval_episodes,
            "fixed_starts": args.fixed_starts,
            "algo": algo,
            "overrides": list(args.override),
            "config_dir": args.config_dir,
        }
        if base["threshold"] is not None:
            base["threshold"] = float(base["threshold"])
        check_job(base)
        if base["threshold"] is None and task not in TASKS:  # a task of the user's: its env's own threshold
            cfg = compose_run(**{k: base[k] for k in ("task", "preset", "seed", "episodes", "eval_episodes")},
                              algo={}, overrides=base["overrides"], config_dir=base["config_dir"])  # fmt: skip
            base["threshold"] = gym.spec(cfg.task.env_id).reward_threshold
        jobs += [{**base, "seed": seed} for seed in seeds]
    return jobs


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default=DEFAULT_TASKS, help="comma-separated task= names")
    parser.add_argument("--seeds", default="3", help="a count (from --first-seed), a range 0-9 or a list 3,5,8")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--config-dir", default=None, help="a folder of your own conf groups (task/, algo/)")
    parser.add_argument("--episodes", action="append", default=[], help="training episodes: N or task=N")
    parser.add_argument("--preset", action="append", default=[], help="Deep PILCO preset: NAME or task=NAME")
    parser.add_argument("--threshold", action="append", default=[], help="return to reach: X or task=X")
    parser.add_argument("--eval-episodes", type=int, default=10, help="the runner's test episodes (eval.episodes)")
    parser.add_argument("--fixed-starts", type=int, default=10, help="fixed-start tests after each learning episode")
    parser.add_argument("--set", action="append", default=[], help="algo override key=value (repeatable)")
    parser.add_argument("--override", action="append", default=[], help="any other override, e.g. task.step_s=0")
    parser.add_argument("--jobs", type=int, default=1, help="parallel runs (one core each)")
    parser.add_argument("--dry-run", action="store_true", help="check every input, print the jobs, run nothing")
    parser.add_argument("--verbose", action="store_true", help="print every run's record to stderr")
    args = parser.parse_args(argv)
    for name in ("eval_episodes", "fixed_starts", "first_seed"):
        if getattr(args, name) < 0:
            parser.error(f"--{name.replace('_', '-')} = {getattr(args, name)} must be >= 0")
    if not 1 <= args.jobs <= 64:
        parser.error(f"--jobs = {args.jobs} must be between 1 and 64")
    try:
        seeds = parse_seeds(args.seeds, args.first_seed)
    except ValueError:
        parser.error(f"--seeds = {args.seeds!r}: give a count (3), a range (0-9) or a list (3,5,8)")
    if not seeds or min(seeds) < 0:
        parser.error(f"--seeds = {args.seeds!r} names no seeds (or a negative one)")
    if args.config_dir is not None and not Path(args.config_dir).is_dir():
        parser.error(f"--config-dir = {args.config_dir!r} is not a folder")
    for item in args.set:
        if "=" not in item:
            parser.error(f"--set {item!r}: give key=value")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    try:
        jobs = make_jobs(args)
    except (ValueError, yaml.YAMLError) as err:
        print(f"bench_pilco_gym: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    if args.dry_run:
        print(json.dumps({"jobs": jobs}))
        return
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(_job, jobs))
    if args.verbose:
        for r in results:
            print(json.dumps(r), file=sys.stderr)
    summary = summarise(results, jobs)
    summary.update(
        algo_overrides={k: v for k, _, v in (item.partition("=") for item in args.set)},
        overrides=args.override,
        bench_wall_s=round(time.perf_counter() - start, 1),
    )
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
