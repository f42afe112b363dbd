"""Time Deep PILCO's inner steps at given sizes: one model-training step, one policy step (eager and compiled), one
CMA-ES generation, and what compiling the policy step costs.

Usage::

    taskset -c 0 .venv/bin/python scripts/bench_pilco_steps.py                 # the peer's sizes (below)
    taskset -c 0 .venv/bin/python scripts/bench_pilco_steps.py --compile false --particles 20 --horizon 10
    .venv/bin/python scripts/bench_pilco_steps.py --workers 2 --popsize 32     # CMA-ES on two threads
    taskset -c 0 .venv/bin/python scripts/bench_pilco_steps.py --compile true --no-cmaes --max-segment 24
    taskset -c 0 .venv/bin/python scripts/bench_pilco_steps.py --compile true --cpp-wrapper false  # Python wrapper
    taskset -c 0 .venv/bin/python scripts/bench_pilco_steps.py --floor     # and the matrix products' floor
    taskset -c 0,1 .venv/bin/python scripts/bench_pilco_steps.py --compile false --compare-parallel 2  # or processes

Defaults are the sizes of a public PyTorch Deep PILCO at its defaults (BrunoKM/deep-pilco-torch): 4 continuous
state dims, 1 box action, MC-dropout MLP 2 x 200 with dropout 0.05, model minibatch 100 rows, K = 10 particles,
horizon 24. The synthetic task (a random stable linear system, a saturating reward) only sets the sizes; the data
are random (enough episodes that a minibatch has ``--batch`` rows).

- model step: one Adam step of the dynamics model on a minibatch (forward, backward, update);
- policy step: one rollout of the policy through the frozen model, its backward pass, clipping and an Adam step;
- CMA-ES generation: ask, one batched rollout of the whole population (no gradients), tell;
- compile: the policy step's graphs (forward and backward) compiled in a fresh process into a fresh temporary
  cache (``cold_compile_s``: CPU seconds of that process from the start of the compile to its exit, g++ and any
  compile workers included), then loaded from that cache by another fresh process (``warm_compile_s``: wall s).

Every variant (eager, compiled) is measured in the same process, interleaved in blocks, after a warm-up. Per-step
medians over the blocks, CPU (thread time) and wall, in milliseconds. The last stdout line is one JSON object:
``model_step_ms``, ``policy_step_ms`` (compiled; eager with ``--compile false``), ``eager_policy_step_ms``,
``cmaes_generation_ms`` (CPU medians), ``cold_compile_s``, ``warm_compile_s`` and the sizes; with ``--floor``
also ``model_matmul_floor_ms`` and ``policy_matmul_floor_ms``: the same steps' matrix products alone (forward and
backward, into preallocated outputs), timed in the same blocks, the floor that torch's own products set.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch


def build_agent(args: argparse.Namespace):
    """A Deep PILCO agent on a synthetic task of the given sizes, with enough episodes of random data for one
    minibatch of ``args.batch`` rows (and at least 3)."""
    from sim2real.agents.pilco.agent import PilcoAgent
    from sim2real.agents.pilco.params import PilcoParams
    from sim2real.agents.pilco.spec import PilcoSpec
    from sim2real.envs.task_model import TaskModel

    dims = args.state_dims
    obs_space = gym.spaces.Box(-np.inf, np.inf, (dims,), np.float32)
    if args.discrete:
        act_space: gym.spaces.Discrete | gym.spaces.Box = gym.spaces.Discrete(args.discrete)
    else:
        act_space = gym.spaces.Box(-1.0, 1.0, (args.action_dims,), np.float32)

    def reward(state, action, next_state, class_probs):
        return torch.exp(-0.5 * (next_state**2).sum(-1))

    task = PilcoSpec(obs_space, act_space, TaskModel(reward=reward, episode_length=args.horizon + 1, name="synthetic"))
    params = PilcoParams(
        hidden=args.hidden,
        dropout=args.dropout,
        model_batch=args.batch,
        particles=args.particles,
        horizon=args.horizon,
        policy_hidden=args.policy_hidden,
        policy_features=args.policy_features,
        policy_bases=args.policy_bases,
        covariance=args.covariance,
        random_episodes=1,
        compile="false",
        workers=args.workers,
    )
    agent = PilcoAgent(params=params, task=task, seed=0)
    rng = np.random.default_rng(0)
    a_matrix = np.eye(dims) + 0.05 * rng.normal(size=(dims, dims))
    for _ in range(max(3, math.ceil(args.batch / (args.horizon + 1)))):
        obs = rng.normal(size=dims).astype(np.float32)
        for _ in range(args.horizon + 1):
            action = int(rng.integers(args.discrete)) if args.discrete else rng.uniform(-1, 1, args.action_dims)
            nxt = (a_matrix @ obs + 0.1 * np.resize(action, dims) + 0.01 * rng.normal(size=dims)).astype(np.float32)
            agent.observe(obs, action, 0.0, nxt, False, False)
            obs = nxt
        agent.episodes.append(agent._episode_arrays(agent.current))
        agent.current = []
    return agent


_WORKER: dict[str, Any] = {}


def _worker_init(args: argparse.Namespace) -> None:
    """A process of the pool: the same agent (same seed, same data), one thread, an eager rollout."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    agent = build_agent(args)
    _WORKER.update(agent=agent, problem=agent.rollout_problem(), noise=agent.draw_noise())


def _worker_score(vectors: np.ndarray) -> np.ndarray:
    """Objectives of a slice of the population, on the worker's common noise."""
    from sim2real.agents.pilco.rollout import expected_return

    agent = _WORKER["agent"]
    with torch.no_grad():
        result = expected_return(_WORKER["problem"], agent.policy.unflatten(torch.as_tensor(vectors)), _WORKER["noise"])
    return result.objective.numpy()


def compare_parallel(args: argparse.Namespace, popsize: int, n_params: int) -> dict[str, float]:
    """Wall ms of scoring one CMA-ES population (eager, no gradients) on 1 thread, on ``n`` intra-op threads, and
    split over ``n`` processes (``n`` = ``--compare-parallel``), interleaved in blocks; medians."""
    import multiprocessing

    n = args.compare_parallel
    _worker_init(args)
    population = np.random.default_rng(1).normal(scale=0.5, size=(popsize, n_params)).astype(np.float32)
    slices = np.array_split(population, n)
    times: dict[str, list[float]] = {"threads_1": [], f"threads_{n}": [], f"processes_{n}": []}
    with multiprocessing.get_context("spawn").Pool(n, initializer=_worker_init, initargs=(args,)) as pool:
        pool.map(_worker_score, slices)  # warm-up: the workers have built their agents
        for _ in range(args.blocks):
            for threads in (1, n):
                torch.set_num_threads(threads)
                times[f"threads_{threads}"].append(per_step(lambda: _worker_score(population), args.steps)[1])
            torch.set_num_threads(1)
            times[f"processes_{n}"].append(per_step(lambda: pool.map(_worker_score, slices), args.steps)[1])
    return {name: round(statistics.median(ts), 3) for name, ts in times.items()}


def matmul_floor(
    *, rows: int, layers: list[tuple[int, int]], learns: list[bool], input_grads: bool, repeats: int = 1
) -> Callable[[], None]:
    """The matrix products alone of ``repeats`` forward and backward passes through linear layers of the given
    (in, out) sizes on ``rows`` rows: ``x @ W`` per layer, then ``g @ W.T`` per layer (the first layer's only with
    ``input_grads``) and ``x.T @ g`` per layer whose weights learn (``learns``), into preallocated outputs, with no
    other op: the floor that torch's own matrix products set for a step of those sizes (the model step: the dynamics
    net, its weights learning; the policy step: the policy, learning, and the frozen dynamics net at every horizon
    step, gradients to the inputs throughout)."""
    xs = [torch.randn(rows, n_in) for n_in, _ in layers]
    ws = [torch.randn(n_in, n_out) / math.sqrt(n_in) for n_in, n_out in layers]
    outs = [torch.empty(rows, n_out) for _, n_out in layers]
    grads_in = [torch.empty(rows, n_in) for n_in, _ in layers]
    grads_w = [torch.empty(n_in, n_out) for n_in, n_out in layers]
    first = 0 if input_grads else 1

    def run() -> None:
        for _ in range(repeats):
            for x, w, out in zip(xs, ws, outs, strict=True):
                torch.mm(x, w, out=out)
            for i in reversed(range(len(layers))):
                if i >= first:
                    torch.mm(outs[i], ws[i].t(), out=grads_in[i])
                if learns[i]:
                    torch.mm(xs[i].t(), outs[i], out=grads_w[i])

    return run


def floor_layers(agent: Any, args: argparse.Namespace) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """(in, out) sizes of the dynamics net's layers (hidden and delta head) and of the policy's: an MLP's linear
    layers, or the radial bases' exponent (a linear layer of [h, h^2]) and their output layer."""
    model = agent.model
    dynamics = [(m.in_features, m.out_features) for m in [*model.hidden_layers, model.delta_head]]
    if args.policy_features == "rbf":
        n_in = agent.policy.centres.shape[1]
        policy = [(2 * n_in, args.policy_bases), (args.policy_bases, agent.policy.net[0].out_features)]
    else:
        policy = [(m.in_features, m.out_features) for m in agent.policy.modules() if isinstance(m, torch.nn.Linear)]
    return dynamics, policy


def per_step(fn: Callable[[], Any], steps: int) -> tuple[float, float]:
    """(CPU ms, wall ms) per call of ``fn`` over ``steps`` calls."""
    cpu, wall = time.thread_time(), time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.thread_time() - cpu) / steps * 1e3, (time.perf_counter() - wall) / steps * 1e3


def median_ms(times: list[tuple[float, float]], which: int) -> float:
    return round(statistics.median(t[which] for t in times), 3)


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def compile_child(args: argparse.Namespace, cache: str) -> None:
    """In a fresh process: compile the policy step's graphs into ``cache``; print this process's CPU s when the
    compile began, the compile's wall s and what the cache held (one JSON line)."""
    from sim2real.agents.pilco.compiled import RolloutRunner
    from sim2real.core.clocks import process_cpu_s

    torch.set_num_threads(args.workers)
    torch.set_flush_denormal(True)
    agent = build_agent(args)
    runner = RolloutRunner(mode="true", cache_dir=cache, steps_per_episode=0)
    problem, noise = agent.rollout_problem(), agent.draw_noise()
    before = process_cpu_s()
    prepared = runner.prepare(problem, [agent.policy.population()], noise, grad=True)
    print(json.dumps({"cpu_before_s": before, "wall_s": prepared.compile_s, "cache": prepared.compile_cache}))


def measure_compile(argv: list[str], cache: str) -> dict[str, Any]:
    """Cold (fresh cache) then warm (the same cache) compiles of the policy step, each in a fresh process."""
    out: dict[str, Any] = {}
    for kind in ("cold", "warm"):
        cpu = _children_cpu_s()
        child = subprocess.run(
            [sys.executable, __file__, *argv, "--compile-child", cache], capture_output=True, text=True, timeout=1800
        )
        if child.returncode != 0:
            raise RuntimeError(f"the {kind} compile failed: {child.stderr[-2000:]}")
        report = json.loads(child.stdout.strip().splitlines()[-1])
        out[f"{kind}_compile_s"] = round(_children_cpu_s() - cpu - report["cpu_before_s"], 2)  # CPU s
        out[f"{kind}_compile_wall_s"] = round(report["wall_s"], 2)
        out[f"{kind}_cache"] = report["cache"]
    return out


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def apply_compile_settings(args: argparse.Namespace) -> None:
    """``--max-segment`` and ``--cpp-wrapper``: the compile's settings for this process (and its compile child)."""
    from sim2real.agents.pilco import compiled, rollout

    if args.max_segment is not None:
        rollout.MAX_SEGMENT_STEPS = args.max_segment
    if args.cpp_wrapper is not None:
        compiled.INDUCTOR_OPTIONS["cpp_wrapper"] = args.cpp_wrapper == "true"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line, checked: a bad number exits 2 with its reason."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--state-dims", type=int, default=4)
    parser.add_argument("--action-dims", type=int, default=1, help="box action dims")
    parser.add_argument("--discrete", type=int, default=0, help="n discrete actions instead of a box (0: box)")
    parser.add_argument("--hidden", type=lambda s: [int(v) for v in s.split(",")], default=[200, 200])
    parser.add_argument("--policy-hidden", type=lambda s: [int(v) for v in s.split(",")], default=[64, 64])
    parser.add_argument(
        "--policy-features", default="mlp", choices=["mlp", "rbf"], help="tanh MLP or radial basis functions"
    )
    parser.add_argument("--policy-bases", type=positive_int, default=50, help="radial bases (--policy-features rbf)")
    parser.add_argument("--covariance", default="full", choices=["full", "diag"], help="moment matching's covariance")
    parser.add_argument("--dropout", type=float, default=0.05)
    parser.add_argument("--batch", type=int, default=100, help="model minibatch")
    parser.add_argument("--particles", type=int, default=10)
    parser.add_argument("--horizon", type=int, default=24)
    parser.add_argument("--popsize", type=int, default=None, help="CMA-ES population (default pycma's 4 + 3 ln n)")
    parser.add_argument("--workers", type=int, default=1, help="torch threads during the steps")
    parser.add_argument("--compile", default="both", choices=["both", "true", "false"])
    parser.add_argument("--steps", type=int, default=30, help="steps per timed block")
    parser.add_argument("--blocks", type=int, default=7, help="interleaved blocks per variant")
    parser.add_argument(
        "--compare-parallel",
        type=int,
        default=0,
        metavar="N",
        help="also time one CMA-ES population's scoring on 1 thread, N threads and N processes (wall ms)",
    )
    parser.add_argument(
        "--max-segment", type=positive_int, default=None, metavar="N",
        help="the most rollout steps in one compiled graph (default: the rollout's own, MAX_SEGMENT_STEPS)",
    )  # fmt: skip
    parser.add_argument(
        "--cpp-wrapper", choices=["true", "false"], default=None,
        help="inductor's C++ wrapper around the kernels (default: compiled.INDUCTOR_OPTIONS)",
    )  # fmt: skip
    parser.add_argument(
        "--floor", action="store_true",
        help="also time the matrix products alone of a model step and a policy step at these sizes (their floor)",
    )  # fmt: skip
    parser.add_argument("--cmaes", action=argparse.BooleanOptionalAction, default=True, help="time a CMA-ES generation")
    parser.add_argument("--compile-child", metavar="CACHE", help=argparse.SUPPRESS)  # the compile's own process
    args = parser.parse_args(argv)
    for name in ("state_dims", "action_dims", "batch", "particles", "horizon", "workers", "steps", "blocks"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}")
    if args.discrete < 0 or args.discrete == 1 or args.compare_parallel < 0 or (args.popsize or 2) < 2:
        parser.error("--discrete is 0 (a box) or >= 2, --compare-parallel >= 0, --popsize >= 2")
    if not 0.0 <= args.dropout < 1.0:
        parser.error(f"--dropout must be in [0, 1), got {args.dropout}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    apply_compile_settings(args)
    if args.compile_child:
        return compile_child(args, args.compile_child)

    import cma

    from sim2real.agents.pilco.compiled import RolloutRunner, compiler_available, inductor_options
    from sim2real.agents.pilco.model import model_step
    from sim2real.agents.pilco.rollout import segment_length
    from sim2real.agents.pilco.search import cmaes_options, default_popsize, gradient_step, score_candidates

    torch.set_num_threads(args.workers)
    torch.set_flush_denormal(True)
    agent = build_agent(args)
    data = agent._training_batch()
    problem = agent.rollout_problem()
    noise = agent.draw_noise()
    n_params = agent.policy.n_parameters
    popsize = args.popsize or default_popsize(n_params)
    modes = {"both": ["false", "true"], "true": ["true"], "false": ["false"]}[args.compile]
    if "true" in modes and not compiler_available():
        modes.remove("true")
    cache = tempfile.TemporaryDirectory(prefix="bench_pilco_steps_cache_")
    compile_costs = measure_compile(sys.argv[1:] if argv is None else argv, cache.name) if "true" in modes else {}
    runners = {mode: RolloutRunner(mode=mode, cache_dir=cache.name, steps_per_episode=0) for mode in modes}
    es = cma.CMAEvolutionStrategy(agent.policy.flat().double().numpy(), 0.5, cmaes_options(
        popsize=popsize, bound=5.0, n_parameters=n_params, rng=np.random.default_rng(0)
    ))  # fmt: skip

    def model() -> None:
        model_step(
            agent.model,
            agent.model_opt,
            data,
            batch_size=args.batch,
            min_std=agent.params.min_noise_std,
            generator=agent.generator,
        )

    def policy(runner: RolloutRunner) -> Callable[[], Any]:
        evaluate = runner.evaluator(problem)
        return lambda: gradient_step(
            policy=agent.policy, optimiser=agent.policy_opt, evaluate=evaluate, noise=noise, grad_clip=1.0
        )

    def generation(runner: RolloutRunner) -> Callable[[], Any]:
        evaluate = runner.evaluator(problem)

        def run() -> None:
            candidates = np.asarray(es.ask())
            objective, _ = score_candidates(policy=agent.policy, evaluate=evaluate, vectors=candidates, noise=noise)
            es.tell(list(candidates), list(-objective))

        return run

    variants: dict[str, Callable[[], Any]] = {"model": model}
    if args.floor:
        dynamics, policy_layers = floor_layers(agent, args)
        variants["model_floor"] = matmul_floor(
            rows=args.batch, layers=dynamics, learns=[True] * len(dynamics), input_grads=False
        )
        variants["policy_floor"] = matmul_floor(
            rows=args.particles,
            layers=policy_layers + dynamics,
            learns=[True] * len(policy_layers) + [False] * len(dynamics),
            input_grads=True,
            repeats=args.horizon,
        )
    for mode, runner in runners.items():
        variants[f"policy_{mode}"] = policy(runner)
        if args.cmaes:
            variants[f"cmaes_{mode}"] = generation(runner)
    compile_s = {}
    for name, fn in variants.items():  # warm-up: compiles happen here
        start = time.perf_counter()
        fn()
        compile_s[name] = round(time.perf_counter() - start, 2)
        per_step(fn, 3)
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in variants}
    for _ in range(args.blocks):
        for name, fn in variants.items():
            times[name].append(per_step(fn, args.steps))
    medians = {name: {"cpu_ms": median_ms(ts, 0), "wall_ms": median_ms(ts, 1)} for name, ts in times.items()}
    cache.cleanup()
    best = "true" if "true" in modes else "false"
    result = {
        "model_step_ms": medians["model"]["cpu_ms"],
        "policy_step_ms": medians[f"policy_{best}"]["cpu_ms"],
        "eager_policy_step_ms": medians["policy_false"]["cpu_ms"] if "false" in modes else None,
        "cmaes_generation_ms": medians[f"cmaes_{best}"]["cpu_ms"] if args.cmaes else None,
        "model_matmul_floor_ms": medians["model_floor"]["cpu_ms"] if args.floor else None,
        "policy_matmul_floor_ms": medians["policy_floor"]["cpu_ms"] if args.floor else None,
        "cold_compile_s": compile_costs.get("cold_compile_s"),
        "warm_compile_s": compile_costs.get("warm_compile_wall_s"),
        "compiled": best == "true",
        "sizes": {
            "state_dims": args.state_dims,
            "actions": f"Discrete({args.discrete})" if args.discrete else f"Box({args.action_dims})",
            "hidden": args.hidden,
            "policy_features": args.policy_features,
            "policy_hidden": args.policy_hidden if args.policy_features == "mlp" else None,
            "policy_bases": args.policy_bases if args.policy_features == "rbf" else None,
            "policy_parameters": n_params,
            "covariance": args.covariance,
            "dropout": args.dropout,
            "batch": args.batch,
            "particles": args.particles,
            "horizon": args.horizon,
            "popsize": popsize,
            "workers": args.workers,
            "segment_steps": segment_length(args.horizon),
            "inductor_options": inductor_options(),
        },
        "medians": medians,
        "first_call_s": compile_s,
        "compile": compile_costs,
        "steps_per_block": args.steps,
        "blocks": args.blocks,
    }
    if args.compare_parallel:
        result["population_scoring_wall_ms"] = compare_parallel(args, popsize, n_params)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
