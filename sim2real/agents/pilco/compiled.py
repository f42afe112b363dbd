"""Running the rollout eagerly or through ``torch.compile`` (``algo.compile: auto | true | false``).

What is compiled is :func:`~sim2real.agents.pilco.rollout.rollout_segment`: up to 12 consecutive rollout steps
(a divisor of the horizon), forward and backward, for the whole population at once. The numerics are branch-free,
the visited-state store has a fixed size and the noise is drawn outside, so one graph per gradient mode serves a
whole run. Inductor writes its kernels to ``algo.compile_cache`` (under ``outputs/``), so only the first run on a
machine pays the cold compile (measured: about 50-80 s wall on a shared 2-core machine); later runs load it in a
few seconds. The same run twice gives the same rows, compiled or not (compiled and eager runs agree to float
rounding, not bit for bit).
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from sim2real.agents.pilco.rollout import (
    CommonNoise,
    RolloutProblem,
    RolloutResult,
    expected_return,
    rollout_segment,
    segment_length,
)

log = logging.getLogger(__name__)

#: ``auto`` compiles when one learning episode evaluates at least this many candidate rollout steps (Adam: policy
#: steps x horizon; CMA-ES: generations x horizon x population). Measured on the arena: Adam's 600 per episode save
#: ~0.7 s per episode by compiling, CMA-ES's 8,700 (30 x 10 x 29) ~0.95 s (2.40 -> 1.47 s), against a warm-cache
#: compile of ~5 s; the smoke-test settings (50-240 per episode) stay eager
AUTO_MIN_STEPS_PER_EPISODE = 500


def compiler_available() -> bool:
    """Inductor needs a C++ compiler on CPU."""
    return any(shutil.which(name) for name in (os.environ.get("CXX", ""), "c++", "g++", "clang++") if name)


def should_compile(mode: str, steps_per_episode: int) -> bool:
    """The decision for ``algo.compile`` = ``mode``: a function of the config only (so runs are reproducible)."""
    if mode == "true":
        return True
    if mode == "false":
        return False
    return steps_per_episode >= AUTO_MIN_STEPS_PER_EPISODE and compiler_available()


class RolloutRunner:
    """Evaluates :func:`~sim2real.agents.pilco.rollout.expected_return`, compiled or eager.

    ``new_graphs`` counts the gradient modes compiled (or loaded from the cache) so far.
    """

    def __init__(self, *, mode: str, cache_dir: str, steps_per_episode: int, backend: str = "inductor") -> None:
        self.mode = mode
        self.cache_dir = cache_dir
        self.backend = backend  # "aot_eager" traces the same graphs without generating code (tests)
        self.enabled = should_compile(mode, steps_per_episode)
        self.new_graphs = 0
        self._segment: Callable[..., Any] | None = None
        self._ready: set[bool] = set()  # gradient modes whose graph exists

    @property
    def compiled(self) -> bool:
        return self.enabled

    def evaluate(self, problem: RolloutProblem, params: list[torch.Tensor], noise: CommonNoise) -> RolloutResult:
        """J of the population ``params`` on ``noise`` (compiled when enabled)."""
        if not self.enabled:
            return expected_return(problem, params, noise)
        grad = torch.is_grad_enabled()
        try:
            result = expected_return(
                problem,
                params,
                noise,
                segment=self._compiled(),
                steps_per_segment=segment_length(problem.settings.horizon),
            )
        except Exception as err:  # inductor or the C++ toolchain failed
            if self.mode == "true":
                raise RuntimeError(f"algo.compile = true, but torch.compile failed: {err!r}") from err
            log.warning("torch.compile failed (%r); algo.compile = auto continues eagerly", err)
            self.enabled = False
            return expected_return(problem, params, noise)
        if grad not in self._ready:
            self._ready.add(grad)
            self.new_graphs += 1
        return result

    def evaluator(self, problem: RolloutProblem):
        """``evaluate`` bound to ``problem``: (params, noise) -> RolloutResult."""
        return lambda params, noise: self.evaluate(problem, params, noise)

    def _compiled(self):
        if self._segment is None:
            if "TORCHINDUCTOR_CACHE_DIR" not in os.environ:  # inductor reads it when it first compiles
                path = Path(self.cache_dir).expanduser().resolve()
                path.mkdir(parents=True, exist_ok=True)
                os.environ["TORCHINDUCTOR_CACHE_DIR"] = str(path)
            # a C++ wrapper around the kernels: the Python one cost ~1 us per op (measured: 5.1 -> 4.2 ms per step)
            options: dict[str, Any] | None = {"cpp_wrapper": True} if self.backend == "inductor" else None
            self._segment = torch.compile(
                rollout_segment, fullgraph=True, dynamic=False, backend=self.backend, options=options
            )
        return self._segment
