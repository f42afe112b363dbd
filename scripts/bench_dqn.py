"""Benchmark: Deep Q-Learning compute per training episode (10 iterations, 10 gradient updates) on one core.

Runs ``--episodes`` training episodes of the paper's DQN (conf/algo/dqn.yaml: 2 x 128 ReLU, batch 64) on the
built-in simulator through the runner's own episode loop and clock (compute_s: time inside act / observe /
end_episode), after a warm-up, then compares ``--compare-updates`` of tianshou's update with a bare torch update
of the same network on a batch of the same replay buffer (interleaved, alternating which goes first). Prints one
line per statistic and, last, one JSON object.

    taskset -c 0 .venv/bin/python scripts/bench_dqn.py [--episodes 50] [--threads 1] [--compare-updates 300]

Wall clock (``median_s``) beside CPU time (``median_cpu_s``): on a shared machine the wall clock counts the
time other processes held the core. Target: DQL compute per episode <= 0.015 s (1v2, defaults).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import sys
import time
from typing import TYPE_CHECKING, Any

os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # as sim2real-train does (see sim2real/apps/train.py)

if TYPE_CHECKING:
    from sim2real.agents.dqn import DQNAgent
# torch, tianshou and the agent are imported in main(), after the arguments are checked: a bad one fails at once

TARGET_S = 0.015


def _percentile(values: list[float], q: float) -> float:
    return sorted(values)[int(q * (len(values) - 1))]


class BareUpdate:
    """The same TD update in plain torch: a copy of the agent's network, its own Adam, no framework around it.

    One call: Q(s, a) of the batch, target r + gamma (1 - terminated) max_a' Q(s', a') without gradient, MSE, zero
    grad, backward, Adam step (what tianshou's DQN does with ``target_update_freq=0``, ``is_double=False``).
    """

    def __init__(self, agent: DQNAgent) -> None:
        import torch

        self.net = copy.deepcopy(agent.policy.model)
        self.optim = torch.optim.Adam(self.net.parameters(), lr=agent.params.lr)
        self.gamma = agent.params.gamma

    def __call__(self, obs, act, rew, obs_next, not_done) -> None:
        import torch

        with torch.no_grad():
            target = rew + self.gamma * not_done * self.net(obs_next)[0].max(dim=1).values
        q = self.net(obs)[0].gather(1, act[:, None]).squeeze(1)
        loss = (target - q).pow(2).mean()
        self.optim.zero_grad()
        loss.backward()
        self.optim.step()


def compare_updates(agent: DQNAgent, updates: int) -> dict[str, Any]:
    """CPU seconds (this thread) of tianshou's update and of :class:`BareUpdate`, interleaved."""
    import torch
    from tianshou.utils.torch_utils import policy_within_training_step

    bare = BareUpdate(agent)
    framework, plain = [], []
    for i in range(updates):
        batch, _ = agent.buffer.sample(agent.params.batch_size)
        tensors = (
            torch.as_tensor(batch.obs, dtype=torch.float32),
            torch.as_tensor(batch.act, dtype=torch.long),
            torch.as_tensor(batch.rew, dtype=torch.float32),
            torch.as_tensor(batch.obs_next, dtype=torch.float32),
            torch.as_tensor(~batch.terminated, dtype=torch.float32),
        )
        for first in (i % 2 == 0, i % 2 == 1):
            start = time.thread_time()
            if first:
                with policy_within_training_step(agent.policy):
                    agent.algorithm.update(buffer=agent.buffer, sample_size=agent.params.batch_size)
                framework.append(time.thread_time() - start)
            else:
                bare(*tensors)
                plain.append(time.thread_time() - start)
    ts_ms, bare_ms = 1000 * statistics.median(framework), 1000 * statistics.median(plain)
    return {
        "updates_compared": updates,
        "tianshou_update_cpu_ms": round(ts_ms, 3),
        "bare_torch_update_cpu_ms": round(bare_ms, 3),
        "tianshou_overhead_cpu_ms": round(ts_ms - bare_ms, 3),
        "tianshou_overhead_share": round((ts_ms - bare_ms) / ts_ms, 3),
    }


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="timed training episodes (at least 1)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (at least 1)")
    parser.add_argument("--case", default="1v2", help="a case preset (conf/case)")
    parser.add_argument("--compare-updates", type=int, default=300, help="updates in the comparison (0: none)")
    args = parser.parse_args(argv)
    for key in ("episodes", "threads"):
        if getattr(args, key) < 1:
            parser.error(f"--{key} must be at least 1, got {getattr(args, key)}")
    if args.compare_updates < 0:
        parser.error(f"--compare-updates must be at least 0, got {args.compare_updates}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from sim2real.experiment.factory import build_arena_env

    try:
        env = build_arena_env(case=args.case, backend="sim")
    except ValueError as err:
        print(f"bench_dqn.py: error: {err}", file=sys.stderr)
        return 2
    import numpy as np
    import torch

    from sim2real.agents.dqn import make_agent
    from sim2real.agents.dqn_params import DQNParams
    from sim2real.experiment.runner.episode import run_episode
    from sim2real.experiment.runner.seeding import seed_everything

    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)  # as sim2real-train (torch_flush_denormal: true)
    seed_everything(0)
    agent = make_agent(DQNParams(), env, seed=0)
    run_episode(env, agent, learn=True, seed=0)  # not timed: first-episode effects
    results = [run_episode(env, agent, learn=True) for _ in range(args.episodes)]
    wall = [r.compute_s for r in results]
    cpu = [r.compute_cpu_s for r in results]
    summary: dict[str, Any] = {
        "benchmark": "dqn_compute_per_training_episode",
        "episodes": args.episodes,
        "iterations_per_episode": results[0].n_iterations,
        "updates_per_episode": agent.n_updates // (args.episodes + 1),
        "torch_threads": torch.get_num_threads(),
        "median_s": round(statistics.median(wall), 4),
        "p90_s": round(_percentile(wall, 0.9), 4),
        "max_s": round(max(wall), 4),
        "median_cpu_s": round(statistics.median(cpu), 4),
        "p90_cpu_s": round(_percentile(cpu, 0.9), 4),
        "target_s": TARGET_S,
        "meets_target_cpu": statistics.median(cpu) <= TARGET_S,
    }
    if args.compare_updates:
        np_state = np.random.get_state()
        summary |= compare_updates(agent, args.compare_updates)
        np.random.set_state(np_state)
    for key in ("median_s", "median_cpu_s", "p90_s", "max_s", "tianshou_update_cpu_ms", "bare_torch_update_cpu_ms"):
        if key in summary:
            print(f"{key}: {summary[key]}")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
