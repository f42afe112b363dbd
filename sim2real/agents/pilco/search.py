"""Policy search on the particle objective: Adam through the rollout, or CMA-ES on the flattened parameters.

Both see the objective through an :class:`Objective`: J of a population (P, n) of flat policy vectors (or of the
policy module itself, for gradients) on the current common random numbers. CMA-ES (pycma) evaluates each
generation's whole population as one batched rollout on the same noise, so candidates are compared on the same
draws; its standard normals come from the agent's own numpy generator (no global random state is touched).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import torch

from sim2real.agents.pilco.policy import Policy
from sim2real.agents.pilco.rollout import CommonNoise, RolloutResult

#: J of a population on given noise: (policy params list, noise) -> RolloutResult
Evaluate = Callable[[list[torch.Tensor], CommonNoise], RolloutResult]
#: a CMA-ES loss for candidates whose rollout was not finite (it minimises; J is >= -horizon x |reward| anyway)
NON_FINITE_LOSS = 1.0e12


@dataclass
class SearchStats:
    """What a policy search reports (diagnostics.jsonl)."""

    objective_first: float = float("nan")
    objective_last: float = float("nan")
    skipped_steps: int = 0
    evaluations: int = 0  #: policies evaluated (CMA-ES: candidates; Adam: steps)
    first_step_s: float = 0.0  #: wall seconds of the first step or generation (holds a compile, if any)
    restarts: int = 0
    jitter_retries: list[torch.Tensor] = field(default_factory=list)
    cholesky_failures: list[torch.Tensor] = field(default_factory=list)

    def count(self, result: RolloutResult) -> None:
        self.jitter_retries.append(result.jitter_retries)
        self.cholesky_failures.append(result.cholesky_failures)

    def diagnostics(self) -> dict[str, float]:
        return {
            "policy_objective_first": self.objective_first,
            "policy_objective_last": self.objective_last,
            "policy_skipped_steps": float(self.skipped_steps),
            "policy_evaluations": float(self.evaluations),
            "cmaes_restarts": float(self.restarts),
            "cholesky_jitter_retries": float(sum(int(t) for t in self.jitter_retries)),
            "cholesky_failures": float(sum(int(t) for t in self.cholesky_failures)),
        }


@contextmanager
def intra_op_threads(n: int):
    """Run the block with ``n`` torch intra-op threads, then restore the caller's setting."""
    before = torch.get_num_threads()
    if n != before:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)


def gradient_step(
    *, policy: Policy, optimiser: torch.optim.Optimizer, evaluate: Evaluate, noise: CommonNoise, grad_clip: float
) -> tuple[float | None, RolloutResult]:
    """One Adam step of gradient ascent on J with total-norm clipping; J (None: not finite, step skipped)."""
    result = evaluate(policy.population(), noise)
    objective = result.objective[0]
    if not torch.isfinite(objective):
        return None, result
    optimiser.zero_grad(set_to_none=True)
    (-objective).backward()
    norm = torch.nn.utils.clip_grad_norm_(policy.parameters(), grad_clip)
    if not torch.isfinite(norm):
        return None, result
    optimiser.step()
    return float(objective.detach()), result


def adam_search(
    *,
    policy: Policy,
    optimiser: torch.optim.Optimizer,
    evaluate: Evaluate,
    draw_noise: Callable[[], CommonNoise],
    iterations: int,
    crn_steps: int,
    grad_clip: float,
) -> SearchStats:
    """``iterations`` Adam steps of gradient ascent on J (total-norm clipping); non-finite steps are skipped."""
    stats = SearchStats()
    noise = draw_noise()
    start = time.perf_counter()
    for it in range(iterations):
        if it == 1:
            stats.first_step_s = time.perf_counter() - start
        if it > 0 and it % crn_steps == 0:
            noise = draw_noise()
        value, result = gradient_step(
            policy=policy, optimiser=optimiser, evaluate=evaluate, noise=noise, grad_clip=grad_clip
        )
        stats.count(result)
        stats.evaluations += 1
        if value is None:
            stats.skipped_steps += 1
            continue
        stats.objective_first = value if math.isnan(stats.objective_first) else stats.objective_first
        stats.objective_last = value
    return stats


@dataclass(frozen=True, kw_only=True)
class CmaesSettings:
    """pycma settings: ``popsize`` None = pycma's 4 + 3 ln n; ``generations`` in all (restarts included)."""

    popsize: int | None
    sigma0: float
    generations: int
    restarts: int
    crn_steps: int
    bound: float = 5.0  #: parameters are kept in [-bound, bound] (Black-DROPS: 5)


def score_candidates(
    *, policy: Policy, evaluate: Evaluate, vectors: np.ndarray, noise: CommonNoise
) -> tuple[np.ndarray, RolloutResult]:
    """J (P,) of P flat parameter vectors (P, n), evaluated as one batched rollout without gradients."""
    with torch.no_grad():
        result = evaluate(policy.unflatten(torch.as_tensor(vectors, dtype=torch.float32)), noise)
    return result.objective.double().numpy(), result


def cmaes_options(*, popsize: int, bound: float, n_parameters: int, rng: np.random.Generator) -> dict:
    """pycma options: standard normals from ``rng`` (numpy's global generator is never reseeded), bounds, quiet."""
    return {
        "popsize": popsize,
        "bounds": [-bound, bound],
        "randn": lambda *shape: rng.standard_normal(shape),
        "seed": np.nan,  # pycma must not reseed numpy's global generator
        "verbose": -9,
        "CMA_diagonal": n_parameters > 400,  # a full covariance costs O(n^2) memory and O(n^3) updates
    }


def cmaes_search(
    *,
    policy: Policy,
    evaluate: Evaluate,
    draw_noise: Callable[[], CommonNoise],
    settings: CmaesSettings,
    rng: np.random.Generator,
) -> SearchStats:
    """CMA-ES from the policy's current parameters; the policy ends with the best run's distribution mean.

    A run that stops early (pycma's own criteria) is restarted from the same start with twice the population
    (IPOP) while restarts and generations are left. Each run's final mean is scored on that run's last noise;
    the best run wins (by that score, not by a noisy best-ever candidate).
    """
    import cma  # pycma

    stats = SearchStats()
    x0 = policy.flat().double().numpy()
    popsize = settings.popsize or default_popsize(len(x0))
    noise: CommonNoise | None = None
    generation, best = 0, (-math.inf, x0)

    def score(vectors: np.ndarray) -> np.ndarray:
        if noise is None:
            raise RuntimeError("CMA-ES scored candidates before drawing its common noise")
        objective, result = score_candidates(policy=policy, evaluate=evaluate, vectors=vectors, noise=noise)
        stats.count(result)
        stats.evaluations += len(vectors)
        return objective

    while generation < settings.generations:
        options = cmaes_options(popsize=popsize, bound=settings.bound, n_parameters=len(x0), rng=rng)
        es = cma.CMAEvolutionStrategy(np.clip(x0, -settings.bound, settings.bound), settings.sigma0, options)
        while generation < settings.generations and not es.stop():
            if generation % settings.crn_steps == 0:
                noise = draw_noise()
                if math.isnan(stats.objective_first):
                    stats.objective_first = float(score(x0[None])[0])
            start = time.perf_counter()
            candidates = np.asarray(es.ask())
            objective = score(candidates)
            es.tell(list(candidates), [NON_FINITE_LOSS if not np.isfinite(j) else -j for j in objective])
            stats.first_step_s = stats.first_step_s or time.perf_counter() - start
            generation += 1
        mean = np.asarray(es.result.xfavorite)
        value = float(score(mean[None])[0])
        if np.isfinite(value) and value > best[0]:
            best = (value, mean)
        if generation < settings.generations and stats.restarts < settings.restarts:
            stats.restarts += 1
            popsize *= 2
        else:
            break
    stats.objective_last = best[0]
    policy.load_flat(torch.as_tensor(best[1], dtype=torch.float32))
    return stats


def default_popsize(n_parameters: int) -> int:
    """pycma's default population size, 4 + floor(3 ln n)."""
    return 4 + int(3 * math.log(n_parameters))
