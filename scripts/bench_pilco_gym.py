"""Benchmark Deep PILCO on Gymnasium's classic control: Pendulum-v1 (swing-up) and CartPole-v1 (balancing).

Usage::

    .venv/bin/python scripts/bench_pilco_gym.py --seeds 3 --jobs 2          # both tasks, each with its preset
    .venv/bin/python scripts/bench_pilco_gym.py --tasks pendulum --set particles=50
    .venv/bin/python scripts/bench_pilco_gym.py --tasks cartpole --preset-cartpole pilco_balance --verbose

Presets: Pendulum ``algo=pilco_control``, CartPole ``algo=pilco_balance`` (``--preset-<task>``); ``--set`` applies to
both. The envs are the ones ``sim2real-train task=<task>`` builds (``conf/task/<task>.yaml``) and every episode goes
through the runner's own loop (``run_episode``). Per task and seed: ``--episodes-<task>`` training episodes with the
env's own reward and time limit (Pendulum 200 steps, CartPole up to 500); the first ``random_episodes`` act at random.
After every learning episode the greedy policy is tested from 10 fixed starts (``reset(seed=10_000 + i)`` of a
separate env): ``test_return`` is the mean return over them. A uniformly random policy (``algo=random``) is scored
on the same starts (``random_return``). Per task:
``episodes_to_threshold`` = the 1-based training episode after which the test return first reaches ``threshold``
(null: never), ``test_return_final`` = the test return after the last episode, ``compute_s_per_episode_median`` =
wall seconds of the agent's calls (acting, the model fit, the policy search) per learning episode (CPU seconds
beside it). The model
tasks are :mod:`sim2real.envs.classic_control`. The last stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import yaml

#: task config (conf/task/<name>.yaml), default training episodes, the return to reach, the Deep PILCO preset
TASKS: dict[str, dict[str, Any]] = {
    "pendulum": {"episodes": 20, "threshold": -200.0, "preset": "pilco_control"},
    "cartpole": {"episodes": 10, "threshold": 500.0, "preset": "pilco_balance"},
}
TEST_STARTS = 10
TEST_SEED = 10_000


def test_return(env, agent) -> float:
    """Mean return of ``agent``'s greedy episodes (the runner's loop) over the fixed test starts."""
    from sim2real.experiment.runner.episode import run_episode

    return float(np.mean([run_episode(env, agent, learn=False, seed=TEST_SEED + i).reward for i in range(TEST_STARTS)]))


def run_task(task: str, seed: int, episodes: int, params: dict[str, Any]) -> dict[str, Any]:
    """One seed of one task; returns its record."""
    import gymnasium as gym
    import torch

    from sim2real.agents.pilco.agent import make_agent
    from sim2real.agents.pilco.params import PilcoParams
    from sim2real.agents.random_agent import RandomAgent
    from sim2real.envs.gym_task import TaskParams, load_task_model, make_task_env
    from sim2real.experiment.config.presets import preset
    from sim2real.experiment.runner.episode import run_episode
    from sim2real.experiment.runner.seeding import seed_everything

    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # as sim2real-train does (torch_flush_denormal)
    spec, config = TASKS[task], TaskParams(**preset("task", task))  # the env sim2real-train task=<task> builds
    env, test_env = make_task_env(config), make_task_env(config)
    seed_everything(seed)
    agent = make_agent(PilcoParams(**params), env, seed, task=load_task_model(config))
    space = test_env.action_space
    if not isinstance(space, gym.spaces.Discrete | gym.spaces.Box):
        raise TypeError(f"{task}: a random policy needs a Discrete or Box action space, not {space}")
    random_return = test_return(test_env, RandomAgent(space, seed))
    returns, compute, cpu, train_returns, diagnostics = [], [], [], [], []
    for episode in range(episodes):
        result = run_episode(env, agent, learn=True, seed=seed if episode == 0 else None)
        train_returns.append(result.reward)
        info = result.diagnostics
        if not info.get("learned"):
            continue
        compute.append(result.compute_s)
        cpu.append(result.compute_cpu_s)
        returns.append(test_return(test_env, agent))
        keep = ("model_nll", "policy_objective_first", "policy_objective_last", "policy_kept_incumbent", "compile_s")
        diagnostics.append({k: round(float(info[k]), 3) for k in keep if k in info})
    first = next((i for i, r in enumerate(returns) if r >= spec["threshold"]), None)
    learned_from = episodes - len(returns)  # index of the first learning episode
    return {
        "task": task,
        "seed": seed,
        "test_returns": [round(r, 1) for r in returns],
        "train_returns": [round(r, 1) for r in train_returns],
        "episodes_to_threshold": None if first is None else learned_from + first + 1,
        "test_return_final": round(returns[-1], 1) if returns else None,
        "random_return": round(random_return, 1),
        "compute_s": compute,
        "cpu_s": cpu,
        "diagnostics": diagnostics,
    }


def _job(args: tuple) -> dict[str, Any]:
    task, seed, *_ = args
    try:
        return run_task(*args)
    except Exception as err:  # one failed run must not lose the others
        return {"task": task, "seed": seed, "error": repr(err)}


def task_params(preset_name: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The preset's values (``conf/algo/<preset>.yaml``; the rest are PilcoParams defaults), then ``--set``."""
    from sim2real.experiment.config.presets import preset

    return {**preset("algo", preset_name), **overrides}


def summarise(results: list[dict[str, Any]], tasks: list[str]) -> dict[str, Any]:
    from sim2real.experiment.config.presets import preset

    summary: dict[str, Any] = {}
    for task in tasks:
        runs = [r for r in results if r["task"] == task and "error" not in r]
        compute = [c for r in runs for c in r["compute_s"]]
        cpu = [c for r in runs for c in r["cpu_s"]]
        summary[task] = {
            "env": preset("task", task)["env_id"],
            "seeds": len([r for r in results if r["task"] == task]),
            "threshold": TASKS[task]["threshold"],
            "test_return_final": [r["test_return_final"] for r in runs],
            "random_return": statistics.mean(r["random_return"] for r in runs) if runs else None,
            "episodes_to_threshold": [r["episodes_to_threshold"] for r in runs],
            "seeds_reaching_threshold": sum(r["episodes_to_threshold"] is not None for r in runs),
            "compute_s_per_episode_median": round(statistics.median(compute), 3) if compute else None,
            "cpu_s_per_episode_median": round(statistics.median(cpu), 3) if cpu else None,
        }
    summary["errors"] = [r["error"][-300:] for r in results if "error" in r]
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default="pendulum,cartpole")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=0)
    for task, spec in TASKS.items():
        parser.add_argument(f"--episodes-{task}", type=int, default=spec["episodes"], help="training episodes")
        parser.add_argument(f"--preset-{task}", default=spec["preset"], help="conf/algo/<preset>.yaml")
    parser.add_argument("--jobs", type=int, default=2, help="parallel runs (one core each)")
    parser.add_argument("--set", action="append", default=[], help="algo override key=value (repeatable)")
    parser.add_argument("--verbose", action="store_true", help="print every run's record to stderr")
    args = parser.parse_args(argv)
    overrides = {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in args.set)}
    tasks = args.tasks.split(",")
    jobs = [
        (task, seed, getattr(args, f"episodes_{task}"), task_params(getattr(args, f"preset_{task}"), overrides))
        for task in tasks
        for seed in range(args.first_seed, args.first_seed + args.seeds)
    ]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(_job, jobs))
    if args.verbose:
        for r in results:
            print(json.dumps({k: v for k, v in r.items() if k not in ("compute_s", "cpu_s")}), file=sys.stderr)
    summary = summarise(results, tasks)
    presets = {task: getattr(args, f"preset_{task}") for task in tasks}
    summary.update(presets=presets, overrides=overrides, bench_wall_s=round(time.perf_counter() - start, 1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
