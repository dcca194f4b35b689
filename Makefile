# Every target bootstraps .venv first, so a fresh clone needs nothing else: the dependencies at
# the versions and hashes of the lock (requirements-dev-lock.txt: runtime and dev; the image
# installs requirements-lock.txt, runtime only), then the project itself without dependencies.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements-lock.txt
DEV_LOCK := requirements-dev-lock.txt

.PHONY: run test lint lock bench bench-polling bench-concurrency reproduce clean

$(STAMP): pyproject.toml $(DEV_LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet --require-hashes -r $(DEV_LOCK)
	$(BIN)/pip install --quiet --no-deps -e .
	touch $(STAMP)

# Refresh the locks after a change of pyproject.toml's dependencies: kept versions stay unless
# UPGRADE=1. uv resolves for CPython 3.11 on x86-64 Linux (the image's and the machines'); it
# runs from a venv of its own (UV_VENV), not .venv.
UV_VENV ?= /tmp/slipevo-uv
UV_COMPILE = $(UV_VENV)/bin/uv pip compile pyproject.toml --quiet --generate-hashes \
	--python-version 3.11 --python-platform x86_64-manylinux_2_28 \
	--custom-compile-command 'make lock' $(if $(UPGRADE),--upgrade,)
lock:
	test -x $(UV_VENV)/bin/uv || { $(PYTHON) -m venv $(UV_VENV) && \
		$(UV_VENV)/bin/pip install --quiet uv==0.13.15; }
	$(UV_COMPILE) --extra dev -o $(DEV_LOCK)
	$(UV_COMPILE) -c $(DEV_LOCK) -o $(LOCK)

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

# Six quick evolutions through the service (1 worker, 2 workers, --concurrency 2) against the
# same six back to back with `slipevo evolve`; then the model's prediction for larger machines.
bench-concurrency: $(STAMP)
	$(BIN)/python -m benchmarks.concurrency $(BENCH_ARGS_CONCURRENCY)
	$(BIN)/python -m benchmarks.predict

# FULL=1: paper scale, resumable from docs/reproduction/full/runs/; REPRODUCE_ARGS: more options.
reproduce: $(STAMP)
	$(BIN)/slipevo reproduce $(if $(FULL),--full,) $(REPRODUCE_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
