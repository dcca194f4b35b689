# Every target bootstraps .venv from pyproject.toml first, so a fresh clone needs nothing else.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench bench-polling reproduce clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/slipevo db upgrade
	$(BIN)/slipevo serve

test: $(STAMP)
	$(BIN)/pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# The benchmarks run this kernel and the lockstep NumPy one (BENCH_OLD, from git) side by side.
BENCH_OLD ?= 0af8cd3

bench: $(STAMP)
	$(BIN)/python -m benchmarks.run --old $(BENCH_OLD) $(BENCH_ARGS)
	$(BIN)/python -m benchmarks.scaling --old $(BENCH_OLD)
	$(BIN)/python -m benchmarks.ga --old $(BENCH_OLD) $(BENCH_ARGS_GA)

bench-polling: $(STAMP)  # needs wrk (Debian: apt-get install wrk)
	$(BIN)/python -m benchmarks.polling $(BENCH_ARGS_POLLING)

# FULL=1: paper scale, resumable from docs/reproduction/full/runs/; REPRODUCE_ARGS: more options.
reproduce: $(STAMP)
	$(BIN)/slipevo reproduce $(if $(FULL),--full,) $(REPRODUCE_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
