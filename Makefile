# The README's two commands: `make run` and `make test`. Everything else is a helper of those.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export PATH := $(CURDIR)/$(BIN):$(PATH)

.PHONY: run test venv compiled lint typecheck unit bench services system-deps reference diagnoser clean

include frontend.mk

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	@# a real ground station for the MAVLink-out tests; its map/3D extras (vtk, opencv: ~600 MB) are not needed
	$(BIN)/python -m pip install -q --no-deps 'MAVProxy>=1.8.70' && $(BIN)/python -m pip install -q defusedxml pynmeagps pyserial
	@touch $(STAMP)

## venv: the environment in .venv/, with the compiled run engine built (a no-op when it is current)
venv: $(STAMP)
	@$(MAKE) --no-print-directory compiled

## compiled: build the per-tick modules with mypyc (sim_worker/compiled.py; UAVSIM_PURE_PYTHON=1 runs the source)
compiled: $(STAMP)
	@UAVSIM_PURE_PYTHON=1 $(BIN)/python scripts/build_compiled.py

HOST ?= 127.0.0.1
PORT ?= 8000

## run: set up and start the platform on the embedded default (SQLite, local workers, no Redis)
run: venv
	@bash scripts/system-deps.sh node
	@$(MAKE) --no-print-directory frontend-build
	$(BIN)/uavsim serve --host $(HOST) --port $(PORT)

## test: set up and run every test (lint, types, unit/integration, UI, browser, benchmarks)
test: venv services system-deps lint typecheck unit frontend-test e2e bench

services:
	@bash scripts/services.sh

system-deps:
	@bash scripts/system-deps.sh

lint: venv
	$(BIN)/ruff check .

typecheck: venv
	$(BIN)/mypy

unit: venv
	$(BIN)/pytest -q -n 2 --timeout 900 -m "not bench" --ignore=tests/e2e tests

bench: venv
	$(BIN)/pytest -q -s --timeout 1800 -m bench tests/bench

reference: venv
	$(BIN)/uavsim campaign run examples/reference.yaml --out data/reference

## diagnoser: rebuild the shipped diagnoser from its training campaign (bit for bit the committed file)
DIAGNOSER_OUT ?= sim_worker/diagnosis/data/default.skops
DIAGNOSER_RUNS ?= data/diagnosis-train
# numpy and OpenBLAS pick their code paths by the CPU (AVX-512 or AVX2); the flights and the analysis no longer depend
# on them (docs/architecture.md), and the build takes the AVX2 paths anyway, a guard for scikit-learn's own code
DIAGNOSER_ENV := NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR" OPENBLAS_CORETYPE=Haswell
diagnoser: venv
	$(DIAGNOSER_ENV) $(BIN)/uavsim campaign run examples/diagnosis-train.yaml --out $(DIAGNOSER_RUNS) --quiet
	$(DIAGNOSER_ENV) $(BIN)/uavsim diagnose train $(DIAGNOSER_RUNS) --out $(DIAGNOSER_OUT)

clean:
	rm -rf $(VENV) data .pytest_cache .mypy_cache .ruff_cache build sim_worker/_compiled.json
	find sim_worker -name '*.so' -delete
