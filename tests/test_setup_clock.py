"""Clean clocks: set-up and compiling are recorded in setup.csv, never in an episode's compute_s; the compile
cache is where algo.compile_cache says, whatever torch did first."""

import os
import tempfile
from pathlib import Path

import pandas as pd
import pytest
import torch

from sim2real.agents.pilco import compiled
from sim2real.experiment.runformat.columns import SETUP_COLUMNS

#: a short Deep PILCO run with compiling forced on: small networks, so that the whole run takes seconds
TINY = [
    "train.episodes=7",
    "eval.episodes=1",
    "algo.compile=true",
    "algo.hidden=[32,32]",
    "algo.class_hidden=[16]",
    "algo.policy_hidden=[16]",
    "algo.particles=8",
    "algo.model_iterations=30",
    "algo.policy_iterations=20",
    "output.progress=false",
]


def _check_clean_clocks(run_dir: Path, cache: str) -> pd.Series:
    """The set-up row holds the compile and no episode compiles anything (timings are the benchmarks' business:
    scripts/bench_pilco.py reports the first learning episode against the others). Returns the row."""
    setup = pd.read_csv(run_dir / "setup.csv")
    assert list(setup.columns) == list(SETUP_COLUMNS) and len(setup) == 1
    row = setup.iloc[0]
    assert row["session"] == 0 and row["resumed_at"] == 0 and row["compile_cache"] == cache
    assert 0.0 < row["compile_s"] <= row["setup_s"] and 0.0 < row["compile_cpu_s"] <= row["setup_cpu_s"]
    diagnostics = pd.read_json(run_dir / "diagnostics.jsonl", lines=True)
    assert len(diagnostics) > 0 and (diagnostics["compile_s"].fillna(0.0) == 0.0).all()  # nothing compiled inside
    return row


def test_a_forced_compile_is_set_up_time_not_episode_time(train_cli, tmp_path, monkeypatch, capsys):
    """aot_eager traces the rollout's graphs, forward and backward, as inductor does (seconds, no C++)."""
    monkeypatch.setattr(compiled, "DEFAULT_BACKEND", "aot_eager")
    torch._dynamo.reset()
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    assert train_cli([*TINY, f"algo.compile_cache={cache}", f"hydra.run.dir={run_dir}"]) == 0
    _check_clean_clocks(run_dir, "cold")
    console, log = capsys.readouterr().out, (run_dir / "train.log").read_text()
    first_run = f"compiling the Deep PILCO rollout: first run on this machine, about {compiled.COLD_COMPILE_CPU_S} s"
    for shown in (console, log):  # announced before the silence, and what it cost after it
        assert first_run in shown
        assert f"cached in {cache.resolve()}" in shown and "compiled the Deep PILCO rollout in" in shown
    torch._dynamo.reset()


def test_a_second_run_in_the_same_process_says_it_compiled_nothing(train_cli, tmp_path, monkeypatch):
    """A sweep's warm worker: the shapes were compiled by an earlier job in this process, so nothing is compiled
    and setup.csv says warm (not a cold compile of 0 s)."""
    monkeypatch.setattr(compiled, "DEFAULT_BACKEND", "aot_eager")
    torch._dynamo.reset()
    cache = tmp_path / "cache"
    for name in ("first", "second"):
        assert train_cli([*TINY, f"algo.compile_cache={cache}", f"hydra.run.dir={tmp_path / name}"]) == 0
    _check_clean_clocks(tmp_path / "first", "cold")
    _check_clean_clocks(tmp_path / "second", "warm")
    assert "already compiled in this process" in (tmp_path / "second" / "train.log").read_text()
    assert "already compiled in this process" not in (tmp_path / "first" / "train.log").read_text()
    torch._dynamo.reset()


@pytest.mark.slow
def test_a_cold_inductor_compile_is_set_up_time_and_the_next_run_loads_it(train_cli, tmp_path, recwarn):
    """Inductor into an empty cache (a cold compile), then the same shapes again (warm: loaded from that cache).
    The compile shows the user none of inductor's internal deprecation warnings."""
    if not compiled.compiler_available():
        pytest.skip("torch.compile needs a C++ compiler")
    from torch._inductor.utils import clear_caches

    torch._dynamo.reset()
    cache = tmp_path / "cache"
    assert train_cli([*TINY, f"algo.compile_cache={cache}", f"hydra.run.dir={tmp_path / 'cold'}"]) == 0
    cold = _check_clean_clocks(tmp_path / "cold", "cold")
    assert not [w for w in recwarn if "_prims_common" in str(w.message)]
    assert any(cache.rglob("*.py"))  # the kernels went to algo.compile_cache
    torch._dynamo.reset()  # a new process would start without dynamo's in-memory graphs
    assert train_cli([*TINY, f"algo.compile_cache={cache}", f"hydra.run.dir={tmp_path / 'warm'}"]) == 0
    warm = _check_clean_clocks(tmp_path / "warm", "warm")
    assert warm["compile_cpu_s"] < cold["compile_cpu_s"]
    for library in cache.rglob("*.so"):  # cache entries without their libraries: rebuilt, so a cold compile
        library.unlink()
    torch._dynamo.reset()
    clear_caches()  # and the libraries this process loaded, as in a new process
    assert train_cli([*TINY, f"algo.compile_cache={cache}", f"hydra.run.dir={tmp_path / 'rebuilt'}"]) == 0
    _check_clean_clocks(tmp_path / "rebuilt", "cold")
    torch._dynamo.reset()


def test_the_compile_cache_is_pinned_whatever_torch_set_first(tmp_path, monkeypatch):
    from torch._inductor.codecache import CacheBase
    from torch._inductor.runtime.cache_dir_utils import cache_dir

    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", os.environ.get("TORCHINDUCTOR_CACHE_DIR", str(tmp_path / "x")))
    torch.optim.Adam([torch.zeros(1, requires_grad=True)], fused=True)  # imports torch._dynamo: sets the env var
    CacheBase.get_local_cache_path()  # memoised under whatever dir was set before
    pinned = compiled.use_compile_cache(tmp_path / "pinned")
    assert pinned == (tmp_path / "pinned").resolve() and pinned.is_dir()
    assert cache_dir() == str(pinned)
    assert CacheBase.get_local_cache_path().is_relative_to(pinned)


def test_the_default_compile_cache_is_the_per_user_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled.default_compile_cache() == tmp_path / "xdg" / "sim2real" / "torch_compile"
    for unset in ("", "relative/dir"):  # XDG: an empty or relative XDG_CACHE_HOME is ignored
        monkeypatch.setenv("XDG_CACHE_HOME", unset)
        monkeypatch.setenv("HOME", str(tmp_path / "home"))
        assert compiled.default_compile_cache() == tmp_path / "home" / ".cache" / "sim2real" / "torch_compile"
    runner = compiled.RolloutRunner(mode="false", cache_dir=None, steps_per_episode=0)
    assert runner.cache_path == compiled.default_compile_cache()


def test_the_compile_options_are_inductors_own_and_yield_to_its_environment_variables(monkeypatch):
    from torch._inductor import config

    for key in compiled.INDUCTOR_OPTIONS:  # each a real inductor setting (a typo would be ignored by torch.compile)
        owner, _, name = key.rpartition(".")
        assert hasattr(getattr(config, owner) if owner else config, name), key
    for variable in compiled.INDUCTOR_OPTION_VARIABLES.values():
        monkeypatch.delenv(variable, raising=False)
    assert compiled.inductor_options() == compiled.INDUCTOR_OPTIONS
    monkeypatch.setenv("TORCHINDUCTOR_VEC_ISA_OK", "0")  # the user asks torch to probe the instruction sets again
    options = compiled.inductor_options()
    assert "cpp.vec_isa_ok" not in options
    assert options == {"cpp_wrapper": True, "cpp_cache_precompile_headers": False}


def test_tests_never_write_the_real_user_cache():
    assert Path(os.environ["XDG_CACHE_HOME"]).is_relative_to(tempfile.gettempdir())  # tests/conftest.py sets it


def test_compile_only_compiles_and_keeps_no_run_dir(train_cli, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(compiled, "DEFAULT_BACKEND", "aot_eager")
    torch._dynamo.reset()
    run_dir = tmp_path / "outputs" / "run"
    args = [*TINY, "compile_only=true", f"algo.compile_cache={tmp_path / 'cache'}", f"hydra.run.dir={run_dir}"]
    assert train_cli(args) == 0
    out = capsys.readouterr().out
    assert "compiling the Deep PILCO rollout" in out and "compile_only: compiled in" in out
    assert not run_dir.exists()  # nothing was run, nothing is kept
    assert train_cli(["algo=dqn", "compile_only=true", f"hydra.run.dir={run_dir}"]) == 0
    assert "compile_only: this run compiles nothing" in capsys.readouterr().out and not run_dir.exists()
    torch._dynamo.reset()
