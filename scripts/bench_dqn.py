"""Benchmark: Deep Q-Learning compute per training episode (10 iterations, 10 gradient updates) on one core.

Runs ``--episodes`` training episodes of the paper's DQN (conf/algo/dqn.yaml: 2 x 128 ReLU, batch 64) on the
built-in simulator through the runner's own episode loop and clock (compute_s: time inside act / observe /
end_episode), after a warm-up. Prints one line per statistic and, last, one JSON object.

    .venv/bin/python scripts/bench_dqn.py [--episodes 50] [--threads 1]

Target (issue 3): median <= 0.1 s per episode; the paper's DQL took about 3 s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # as sim2real-train does (see sim2real/apps/train.py)

import torch

from sim2real.agents.dqn import make_agent
from sim2real.agents.dqn_params import DQNParams
from sim2real.experiment.factory import build_arena_env
from sim2real.experiment.runner.episode import run_episode
from sim2real.experiment.runner.seeding import seed_everything

TARGET_S = 0.1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="timed training episodes")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--case", default="1v2")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    seed_everything(0)
    env = build_arena_env(case=args.case, backend="sim")
    agent = make_agent(DQNParams(), env, seed=0)
    run_episode(env, agent, learn=True, seed=0)  # not timed: first-episode effects
    results = [run_episode(env, agent, learn=True) for _ in range(args.episodes)]
    compute_s = [r.compute_s for r in results]
    summary = {
        "benchmark": "dqn_compute_per_training_episode",
        "episodes": args.episodes,
        "iterations_per_episode": results[0].n_iterations,
        "updates_per_episode": agent.n_updates // (args.episodes + 1),
        "torch_threads": torch.get_num_threads(),
        "median_s": round(statistics.median(compute_s), 4),
        "p90_s": round(sorted(compute_s)[int(0.9 * (len(compute_s) - 1))], 4),
        "max_s": round(max(compute_s), 4),
        "target_s": TARGET_S,
        "meets_target": statistics.median(compute_s) <= TARGET_S,
    }
    for key in ("median_s", "p90_s", "max_s"):
        print(f"{key}: {summary[key]}")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
