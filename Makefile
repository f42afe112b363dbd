# Two commands do all the set-up on a fresh machine with Python >= 3.11 and pip:
#   make train   creates .venv, installs, trains Deep PILCO on the built-in simulator
#   make test    creates .venv, installs with dev extras, runs the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# CPU build by default; a GPU user sets TORCH_SPEC, e.g. make train TORCH_SPEC='torch==2.13.0 --index-url <cuda index>'
TORCH_SPEC ?= torch==2.13.0
ARGS ?=

.PHONY: train test lint bench bench-dqn clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet $(TORCH_SPEC)
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

train: $(BIN)/.installed
	$(BIN)/sim2real-train $(ARGS)

test: $(BIN)/.installed
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q $(ARGS)

lint: $(BIN)/.installed
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

bench: $(BIN)/.installed
	$(BIN)/python scripts/bench_sim.py

bench-dqn: $(BIN)/.installed
	$(BIN)/python scripts/bench_dqn.py

clean:
	rm -rf $(VENV) build *.egg-info
