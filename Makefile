# Quick start: `make run` (set up, run the default experiment), `make test` (set up, check the
# installed wheel, run the tests).
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
ARGS   ?=

.PHONY: setup run test lint check-install bench ui clean

# (Re)create the project's virtualenv when pyproject.toml changes.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/romexp $(ARGS)

test: $(STAMP) check-install
	$(BIN)/python -m pytest -q $(ARGS)

# ruff (lint rules and formatting) and mypy, configured in pyproject.toml; mypy's cache is .mypy_cache.
lint: $(STAMP)
	$(BIN)/ruff check romexp tests benchmarks
	$(BIN)/ruff format --check romexp tests benchmarks
	$(BIN)/mypy romexp

# The wheel of this checkout in a fresh venv (deps from the package index and pip's cache),
# run from an unrelated directory: --help of both commands, a tiny run, a user's component.
check-install: $(STAMP)
	ROMEXP_CHECK_INSTALL=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_install.py

bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py $(ARGS)
	$(BIN)/python benchmarks/fit_timing.py

ui: $(STAMP)
	$(BIN)/mlflow ui --backend-store-uri sqlite:///$(CURDIR)/outputs/mlflow.db --port 5000

clean:
	rm -rf outputs/runs outputs/multirun .pytest_cache .mypy_cache .ruff_cache
