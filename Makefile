# The README's two commands: `make run` and `make test`. Everything else is a helper of those.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export PATH := $(CURDIR)/$(BIN):$(PATH)

.PHONY: run test venv lint typecheck unit bench services reference clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

HOST ?= 127.0.0.1
PORT ?= 8000

## run: set up and start the platform on the embedded default (SQLite, local workers, no Redis)
run: venv
	$(BIN)/uavsim serve --host $(HOST) --port $(PORT)

## test: set up and run every test (lint, types, unit/integration, benchmarks)
test: venv services lint typecheck unit bench

services:
	@bash scripts/services.sh

lint: venv
	$(BIN)/ruff check .

typecheck: venv
	$(BIN)/mypy

unit: venv
	$(BIN)/pytest -q -n 2 --timeout 900 -m "not bench" tests

bench: venv
	$(BIN)/pytest -q -s --timeout 1800 -m bench tests/bench

reference: venv
	$(BIN)/uavsim campaign run examples/reference.yaml --out data/reference

clean:
	rm -rf $(VENV) data .pytest_cache .mypy_cache .ruff_cache
