"""Benchmark Deep PILCO (``algo=pilco``) on the arena cases: learning speed, final quality, compute per episode.

Usage::

    .venv/bin/python scripts/bench_pilco.py --backend sim --seeds 7 --episodes 20 --jobs 2
    .venv/bin/python scripts/bench_pilco.py --runner ...     # through sim2real-train (the real runner)
    .venv/bin/python scripts/bench_pilco.py --set policy_iterations=60 --set particles=10
    .venv/bin/python scripts/bench_pilco.py --set optimizer=cmaes --set workers=2

Per run: ``episodes_to_optimal`` = the 1-based training episode whose reward first reaches the oracle's optimum
(null if none); ``final_test_reward`` = mean reward of ``--tests`` greedy test episodes after training. Compute per
episode = wall seconds inside ``act`` + ``end_episode`` of a learning episode (the runner's ``compute_s``); CPU per
episode = CPU seconds of the process in ``end_episode`` (own loop only; every thread of the process counts, so
``workers=2`` shows its real cost). Per case and over all runs. A compile (``algo.compile``) happens before the
first episode, in the agent's ``prepare()`` as in ``sim2real-train``, and shows in ``compile_s``, not in the
medians; ``first_learning_over_median`` is, per run, the first learning episode's compute over the median of the
later ones. The last stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``key=value`` strings (YAML values) -> dict."""
    out = {}
    for item in items:
        key, _, value = item.partition("=")
        out[key] = yaml.safe_load(value)
    return out


def run_own_loop(case: str, backend: str, seed: int, episodes: int, tests: int, overrides: dict) -> dict[str, Any]:
    """One run in process through the runner's own episode loop (``run_episode``), seeded as sim2real-train seeds:
    train episodes (explore, learn), then greedy tests; no files written."""
    import torch

    from sim2real.agents.pilco.agent import make_agent
    from sim2real.agents.pilco.params import PilcoParams
    from sim2real.experiment.factory import build_arena_env
    from sim2real.experiment.runner.episode import run_episode
    from sim2real.experiment.runner.seeding import seed_everything

    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # as sim2real-train does (torch_flush_denormal)
    env = build_arena_env(case=case, backend=backend)
    seed_everything(seed)  # after the env, before the agent: the order of sim2real-train's factory
    optimal = env.oracle.reward
    agent = make_agent(PilcoParams(**overrides), env, seed)
    compile_s = agent.prepare().compile_s  # set-up, as the runner does: no episode pays for the compile
    rewards, compute, cpu, nan_seen = [], [], [], False
    for episode in range(episodes):
        result = run_episode(env, agent, learn=True, seed=seed if episode == 0 else None)
        info = result.diagnostics
        nan_seen |= any(isinstance(v, float) and math.isnan(v) for k, v in info.items() if k.startswith("model_"))
        compile_s += float(info.get("compile_s", 0.0))
        rewards.append(result.reward)
        if info.get("learned"):
            compute.append(result.compute_s)
            cpu.append(result.compute_cpu_s)
    test = [run_episode(env, agent, learn=False).reward for _ in range(tests)]
    record = run_result(case, seed, optimal, rewards, test, compute)
    return {**record, "cpu_s": cpu, "nan": nan_seen, "compile_s": round(compile_s, 2)}


def run_result(
    case: str, seed: int, optimal: float, train_rewards: list[float], test_rewards: list[float], compute: list[float]
) -> dict[str, Any]:
    """One run's record: ``episodes_to_optimal`` is the 1-based first training episode reaching the optimum."""
    first = next((i + 1 for i, r in enumerate(train_rewards) if r >= optimal - 1e-9), None)
    return {
        "case": case,
        "seed": seed,
        "optimal": optimal,
        "train_rewards": train_rewards,
        "episodes_to_optimal": first,
        "final_test_reward": float(np.mean(test_rewards)) if test_rewards else float("nan"),
        "compute_s": compute,
        "nan": False,
    }


def run_real_runner(case: str, backend: str, seed: int, episodes: int, tests: int, overrides: dict) -> dict[str, Any]:
    """One run through ``sim2real-train``; results read back from its episodes.csv."""
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        args = [
            sys.executable, "-c", "from sim2real.apps.train import main; main()",
            "algo=pilco", f"case={case}", f"backend={backend}", f"seed={seed}",
            f"train.episodes={episodes}", f"eval.episodes={tests}", "output.progress=false",
            f"hydra.run.dir={tmp}/run",
            *(f"algo.{k}={json.dumps(v)}" for k, v in overrides.items()),
        ]  # fmt: skip
        proc = subprocess.run(args, capture_output=True, text=True, timeout=3600)
        if proc.returncode != 0:
            return {"case": case, "seed": seed, "error": proc.stderr[-2000:], "nan": True}
        from sim2real.experiment.runformat.layout import RunDir

        table = pd.read_csv(RunDir(Path(tmp) / "run").episodes_csv)
    from sim2real.agents.pilco.params import PilcoParams

    train, test = table[table.phase == "train"], table[table.phase == "test"]
    random_episodes = int(overrides.get("random_episodes", PilcoParams.random_episodes))
    compute = train.compute_s.tolist()[random_episodes - 1 :]
    optimal = float(table.optimal_reward.iloc[0])
    return run_result(case, seed, optimal, train.reward.tolist(), test.reward.tolist(), compute)


def _job(args: tuple) -> dict[str, Any]:
    runner, *rest = args
    try:
        return (run_real_runner if runner else run_own_loop)(*rest)
    except Exception as err:
        return {"case": rest[0], "seed": rest[2], "error": repr(err), "nan": True}


def first_over_median(compute: list[float]) -> float | None:
    """The first learning episode's compute over the median of the later ones (None with fewer than 2)."""
    if len(compute) < 2 or statistics.median(compute[1:]) <= 0:
        return None
    return round(compute[0] / statistics.median(compute[1:]), 2)


def summarise(results: list[dict[str, Any]], cases: list[str]) -> dict[str, Any]:
    summary: dict[str, Any] = {}
    all_compute, all_cpu = [], []
    for case in cases:
        runs = [r for r in results if r["case"] == case and "error" not in r]
        firsts = [r["episodes_to_optimal"] if r["episodes_to_optimal"] is not None else math.inf for r in runs]
        median = statistics.median(firsts) if firsts else math.inf
        compute = [c for r in runs for c in r["compute_s"]]
        cpu = [c for r in runs for c in r.get("cpu_s", [])]
        all_compute += compute
        all_cpu += cpu
        summary[case] = {
            "seeds": len([r for r in results if r["case"] == case]),
            "episodes_to_optimal_median": None if math.isinf(median) else median,
            "episodes_to_optimal": [r["episodes_to_optimal"] for r in runs],
            "seeds_reaching_90pct": sum(r["final_test_reward"] >= 0.9 * r["optimal"] for r in runs),
            "final_test_reward": [r["final_test_reward"] for r in runs],
            "compute_s_per_episode_median": statistics.median(compute) if compute else None,
            "cpu_s_per_episode_median": statistics.median(cpu) if cpu else None,
            "compile_s": [r.get("compile_s") for r in runs],
            "first_learning_over_median": [first_over_median(r["compute_s"]) for r in runs],
        }
    summary["compute_s_per_episode_median"] = statistics.median(all_compute) if all_compute else None
    summary["cpu_s_per_episode_median"] = statistics.median(all_cpu) if all_cpu else None  # end_episode only
    summary["nan_runs"] = sum(bool(r.get("nan")) for r in results)
    summary["errors"] = [r["error"][-300:] for r in results if "error" in r]
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="sim", help="backend preset: sim or twin")
    parser.add_argument("--cases", default="1v1,1v2")
    parser.add_argument("--seeds", type=int, default=7)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=20, help="training episodes per run")
    parser.add_argument("--tests", type=int, default=5, help="greedy test episodes after training")
    parser.add_argument("--jobs", type=int, default=2, help="parallel runs (one core each)")
    parser.add_argument("--runner", action="store_true", help="run through sim2real-train instead of the own loop")
    parser.add_argument("--set", action="append", default=[], help="algo override key=value (repeatable)")
    parser.add_argument("--verbose", action="store_true", help="print every run's result")
    args = parser.parse_args(argv)
    for name, least in (("seeds", 1), ("first_seed", 0), ("episodes", 1), ("tests", 0), ("jobs", 1)):
        if getattr(args, name) < least:
            parser.error(f"--{name.replace('_', '-')} must be at least {least}, got {getattr(args, name)}")
    overrides = parse_overrides(args.set)
    cases = args.cases.split(",")
    jobs = [
        (args.runner, case, args.backend, seed, args.episodes, args.tests, overrides)
        for case in cases
        for seed in range(args.first_seed, args.first_seed + args.seeds)
    ]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(_job, jobs))
    if args.verbose:
        for r in results:
            print(json.dumps({k: v for k, v in r.items() if k not in ("compute_s", "cpu_s")}), file=sys.stderr)
    summary = summarise(results, cases)
    summary.update(backend=args.backend, episodes=args.episodes, overrides=overrides, runner=args.runner)
    summary["bench_wall_s"] = round(time.perf_counter() - start, 1)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
