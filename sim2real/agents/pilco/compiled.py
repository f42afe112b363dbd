"""Running the rollout eagerly or through ``torch.compile`` (``algo.compile: auto | true | false``).

What is compiled is :func:`~sim2real.agents.pilco.rollout.rollout_segment`: ``segment_length(horizon)``
consecutive rollout steps (the largest divisor of the horizon up to :data:`~sim2real.agents.pilco.rollout.
MAX_SEGMENT_STEPS`), forward and backward, for the whole population at once. The numerics are branch-free, the
visited-state store has a fixed size and the noise is drawn outside, so the graphs compiled for a run's shapes serve
the whole run: :meth:`RolloutRunner.prepare` compiles them during the run's set-up (the runner calls the agent's
``prepare``), before the first episode, and says so on the console and in ``train.log``.

Inductor keeps what it compiled in a cache dir, ``algo.compile_cache`` (default: the per-user cache dir,
:func:`default_compile_cache`), so only the first run of a given shape on a machine pays a cold compile; later runs
load it in seconds. The same run twice gives the same rows, compiled or not (compiled and eager runs agree to float
rounding, not bit for bit). Measured costs: the docs' Deep PILCO results page.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch

from sim2real.agents.base import CompileCache, Preparation
from sim2real.agents.pilco.rollout import (
    CommonNoise,
    RolloutProblem,
    RolloutResult,
    expected_return,
    rollout_segment,
    segment_length,
)
from sim2real.core.clocks import process_cpu_s

log = logging.getLogger(__name__)

#: ``auto`` compiles when one learning episode evaluates at least this many candidate rollout steps (Adam: policy
#: steps x horizon; CMA-ES: generations x horizon x population): the arena's Adam (600 per episode) and CMA-ES
#: (8,700) compile, the smoke-test settings (50-240 per episode) stay eager
AUTO_MIN_STEPS_PER_EPISODE = 500

#: what a cold compile of the arena's default rollout costs on one core, CPU s (the announcement quotes it; the
#: measurements behind it are in the Deep PILCO results page, step costs)
COLD_COMPILE_CPU_S = 30
#: torch.compile's backend: ``inductor`` generates C++ kernels; ``aot_eager`` traces the same graphs (forward and
#: backward) without generating code, in seconds (what the tests use where the compiler itself is not the point)
DEFAULT_BACKEND = "inductor"
#: inductor's options. ``cpp_wrapper``: a C++ wrapper around the kernels (cheaper per step and to compile than
#: the Python one). Two settings cut a cold compile by about a third and change no generated code (measured: the
#: Deep PILCO results page): ``cpp.vec_isa_ok`` trusts the CPU's own flags for the SIMD instruction set instead of
#: building and loading a probe library per instruction set (about 7 s of g++ on a fresh cache), and
#: ``cpp_cache_precompile_headers`` off skips precompiling torch's headers (about 5 s, in the system temp dir,
#: outside ``algo.compile_cache``) that the two graphs' builds did not compile any faster with
INDUCTOR_OPTIONS: dict[str, object] = {
    "cpp_wrapper": True,
    "cpp.vec_isa_ok": True,
    "cpp_cache_precompile_headers": False,
}

#: the environment variables that set those options in torch: where a user sets one, theirs wins
INDUCTOR_OPTION_VARIABLES = {
    "cpp.vec_isa_ok": "TORCHINDUCTOR_VEC_ISA_OK",
    "cpp_cache_precompile_headers": "TORCHINDUCTOR_CPP_CACHE_PRECOMPILE_HEADERS",
    "cpp_wrapper": "TORCHINDUCTOR_CPP_WRAPPER",
}

#: a deprecation inside inductor's own lowering code, printed once per compile to the user's console: nothing the
#: user (or this project) calls, so nothing they can act on; only this message is silenced
INDUCTOR_INTERNAL_WARNING = r"`torch\._prims_common\.check` is deprecated"


def inductor_options() -> dict[str, object]:
    """:data:`INDUCTOR_OPTIONS` less those the environment sets (torch's own variables, e.g.
    ``TORCHINDUCTOR_VEC_ISA_OK=0`` to have torch probe the instruction sets again)."""
    return {key: value for key, value in INDUCTOR_OPTIONS.items() if INDUCTOR_OPTION_VARIABLES[key] not in os.environ}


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


def default_compile_cache() -> Path:
    """The per-user cache dir (XDG): ``$XDG_CACHE_HOME/sim2real/torch_compile``, else
    ``~/.cache/sim2real/torch_compile``."""
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    root = Path(base).expanduser() if base and Path(base).expanduser().is_absolute() else Path.home() / ".cache"
    return root / "sim2real" / "torch_compile"


def use_compile_cache(path: Path) -> Path:
    """Make ``path`` (created if missing) the cache dir of every torch.compile cache in this process: inductor's
    kernels and FX graphs, AOT autograd's and dynamo's, whatever torch set before (importing ``torch._dynamo``,
    which building an optimiser does, sets ``TORCHINDUCTOR_CACHE_DIR`` to a dir in the system temp dir, and inductor
    memoises paths below it). Returns the absolute path."""
    resolved = path.expanduser().resolve()
    resolved.mkdir(parents=True, exist_ok=True)
    if os.environ.get("TORCHINDUCTOR_CACHE_DIR") != str(resolved):
        os.environ["TORCHINDUCTOR_CACHE_DIR"] = str(resolved)
        from torch._inductor.utils import clear_caches

        clear_caches()  # the memoised paths under the old dir
    return resolved


def _cache_counts() -> tuple[int, int]:
    """(graphs compiled anew, graphs found) in inductor's FX graph cache and AOT autograd's cache so far in this
    process: a miss, a bypass (a graph the cache cannot hold) or a guard miss compiles anew."""
    from torch._dynamo.utils import counters

    inductor, aot = counters["inductor"], counters["aot_autograd"]
    anew = sum(inductor[f"fxgraph_cache_{k}"] for k in ("miss", "bypass")) + sum(
        aot[f"autograd_cache_{k}"] for k in ("miss", "bypass", "guard_miss")
    )
    return anew, inductor["fxgraph_cache_hit"] + aot["autograd_cache_hit"]


def _libraries(cache: Path) -> int:
    """Compiled libraries (``*.so``) in the cache dir: a compile that adds one built code with the C++ compiler,
    whatever the caches' counters say (an entry found without its library, e.g. in a cache dir that another process
    was writing, is rebuilt)."""
    return sum(1 for _ in cache.rglob("*.so"))


def compiled_graphs() -> int:
    """Graphs dynamo has compiled in this process (each new graph or recompile adds one)."""
    from torch._dynamo.utils import counters

    return counters["stats"]["unique_graphs"]


class RolloutRunner:
    """Evaluates :func:`~sim2real.agents.pilco.rollout.expected_return`, compiled or eager.

    ``cache_dir``: inductor's cache (None: :func:`default_compile_cache`). ``backend``: torch.compile's backend
    (None: :data:`DEFAULT_BACKEND`). ``new_graphs`` counts the graphs dynamo compiled (or loaded from the cache)
    through this runner so far.
    """

    def __init__(self, *, mode: str, cache_dir: str | None, steps_per_episode: int, backend: str | None = None) -> None:
        self.mode = mode
        self.cache_path = Path(cache_dir).expanduser() if cache_dir else default_compile_cache()
        self.backend = backend or DEFAULT_BACKEND
        self.enabled = should_compile(mode, steps_per_episode)
        self.new_graphs = 0
        self._segment: Callable[..., Any] | None = None

    @property
    def compiled(self) -> bool:
        return self.enabled

    def prepare(self, problem: RolloutProblem, populations: Sequence[list[torch.Tensor]], noise: CommonNoise,
                *, grad: bool) -> Preparation:  # fmt: skip
        """Compile the graphs for ``problem``'s shapes now: one evaluation of each population (with its backward
        pass when ``grad``), announced on the log. Nothing when compiling is off (or fails under ``auto``)."""
        if not self.enabled:
            return Preparation()
        cache = use_compile_cache(self.cache_path)
        if not any(cache.iterdir()):
            what = f"first run on this machine, about {COLD_COMPILE_CPU_S} s of CPU"
        else:
            what = f"seconds if this run's shapes are in the cache, else about {COLD_COMPILE_CPU_S} s of CPU"
        log.info("compiling the Deep PILCO rollout: %s; cached in %s", what, cache)
        misses, hits = _cache_counts()
        libraries, graphs = _libraries(cache), compiled_graphs()
        wall, cpu = time.perf_counter(), process_cpu_s()
        for params in populations:
            with torch.set_grad_enabled(grad):
                result = self.evaluate(problem, params, noise)
                if grad and self.enabled:
                    result.objective.sum().backward()
        wall, cpu = time.perf_counter() - wall, process_cpu_s() - cpu
        if not self.enabled:  # auto fell back to eager (evaluate logged why)
            return Preparation()
        new_misses, new_hits = _cache_counts()
        state: CompileCache
        if compiled_graphs() == graphs:  # a warm worker of a sweep: this process compiled these shapes before
            state, how = "warm", "already compiled in this process"
        elif new_misses > misses or new_hits == hits or _libraries(cache) > libraries:
            state, how = "cold", "compiled anew and cached"
        else:
            state, how = "warm", "loaded from the cache"
        log.info("compiled the Deep PILCO rollout in %.1f s (%.1f s of CPU; %s in %s)", wall, cpu, how, cache)
        return Preparation(compile_s=wall, compile_cpu_s=cpu, compile_cache=state)

    def evaluate(self, problem: RolloutProblem, params: list[torch.Tensor], noise: CommonNoise) -> RolloutResult:
        """J of the population ``params`` on ``noise`` (compiled when enabled)."""
        if not self.enabled:
            return expected_return(problem, params, noise)
        graphs = compiled_graphs()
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
        self.new_graphs += compiled_graphs() - graphs
        return result

    def evaluator(self, problem: RolloutProblem):
        """``evaluate`` bound to ``problem``: (params, noise) -> RolloutResult."""
        return lambda params, noise: self.evaluate(problem, params, noise)

    def _compiled(self):
        if self._segment is None:
            use_compile_cache(self.cache_path)
            warnings.filterwarnings("ignore", message=INDUCTOR_INTERNAL_WARNING, category=FutureWarning)
            options: dict[str, Any] | None = inductor_options() if self.backend == "inductor" else None
            self._segment = torch.compile(
                rollout_segment, fullgraph=True, dynamic=False, backend=self.backend, options=options
            )
        return self._segment
