# Two commands do all the set-up on a fresh machine with Python >= 3.11 and pip:
#   make train   creates .venv, installs, trains Deep PILCO on the built-in simulator
#   make test    creates .venv, installs with dev extras, runs the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# CPU build by default; a GPU user sets TORCH_SPEC, e.g. make train TORCH_SPEC='torch==2.13.0 --index-url <cuda index>'
TORCH_SPEC ?= torch==2.13.0
ARGS ?=

.PHONY: train test lint docs docs-serve bench bench-dqn scale-joblib scale-submitit scale-ray bench-launchers clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet $(TORCH_SPEC)
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

# Deep PILCO compiles its rollout (torch.compile) for a run's shapes before the first episode; the compiled code is
# cached per user (~/.cache/sim2real/torch_compile, or algo.compile_cache), so it is paid once per machine.
# `make warm` pays it now for the run ARGS describe (default: the default run), without running an episode;
# `make train` warms the default run's shapes once after an install.
train: $(BIN)/.warm
	$(BIN)/sim2real-train $(ARGS)

warm: $(BIN)/.installed
	$(BIN)/sim2real-train compile_only=true $(ARGS)

$(BIN)/.warm: $(BIN)/.installed
	$(BIN)/sim2real-train compile_only=true
	touch $@

# the README's test command: lint (ruff), the layer contract (import-linter), types (mypy), the docs site (strict:
# a broken link, anchor or reference fails), then the tests on two workers (pytest-xdist; every test writes only to
# its own temporary dir and binds free ports). TEST_WORKERS=0 runs them in one process.
TEST_WORKERS ?= 2
test: lint docs
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -n $(TEST_WORKERS) $(ARGS)

# the documentation site, from docs/ and the docstrings, into build/site/ (mkdocs.yml: strict)
docs: $(BIN)/.installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

docs-serve: $(BIN)/.installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve

lint: $(BIN)/.installed
	$(BIN)/python -m ruff check .
	$(BIN)/python -m ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/python -m mypy

bench: $(BIN)/.installed
	$(BIN)/python scripts/bench_sim.py

bench-dqn: $(BIN)/.installed
	$(BIN)/python scripts/bench_dqn.py

# Scale-out, tested: the same small sweep (DQL, 1v2, SEEDS seeds x EPISODES episodes) through each launcher.
SEEDS ?= 8
EPISODES ?= 100
SWEEP = --seeds $(SEEDS) --episodes $(EPISODES)
RAY_VENV ?= .venv-ray
RAY_BIN := $(RAY_VENV)/bin

# hydra-ray-launcher pins cloudpickle<3, which the joblib launcher's joblib cannot use: Ray gets its own venv.
$(RAY_BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(RAY_VENV)
	$(RAY_BIN)/pip install --quiet --upgrade pip
	$(RAY_BIN)/pip install --quiet $(TORCH_SPEC)
	$(RAY_BIN)/pip install --quiet -e '.[ray]'
	touch $@

scale-joblib: $(BIN)/.installed
	$(BIN)/python scripts/bench_launchers.py --launcher joblib $(SWEEP)

scale-submitit: $(BIN)/.installed
	$(BIN)/python scripts/bench_launchers.py --launcher submitit $(SWEEP)

scale-ray: $(RAY_BIN)/.installed
	RAY_USAGE_STATS_ENABLED=0 $(RAY_BIN)/python scripts/bench_launchers.py --launcher ray $(SWEEP)

bench-launchers: scale-joblib scale-submitit scale-ray
	$(BIN)/python scripts/bench_launchers.py --compare outputs/bench_launchers/joblib \
		outputs/bench_launchers/submitit outputs/bench_launchers/ray

clean:
	rm -rf $(VENV) $(RAY_VENV) build *.egg-info
