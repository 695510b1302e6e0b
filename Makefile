# Quick start: `make run` (set up, run the default experiment), `make test` (set up, lint, check the
# installed wheel, run the tests).
# romexp needs Python >= 3.11 (requires-python in pyproject.toml; the lock pins numpy, scipy, pandas
# releases for >= 3.11): the first of python3.11, 3.12, 3.13, python3 found, or make PYTHON=/path/to/python
PYTHON ?= $(shell for p in python3.11 python3.12 python3.13 python3; do command -v $$p >/dev/null 2>&1 && { command -v $$p; break; }; done)
PY_MIN := 3.11
# one line and exit 1 when an interpreter is older than PY_MIN (run before the venv and pip)
PY_CHECK = import sys; v = tuple(sys.version_info[:2]); need = tuple(map(int, '$(PY_MIN)'.split('.'))); \
  sys.exit(0 if v >= need else 'romexp needs Python $(PY_MIN) or newer; %s is Python %d.%d (make PYTHON=/path/to/python$(PY_MIN); remove $(VENV) if an older Python made it)' % (sys.executable, *v))
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
ARGS   ?=

LOCK   ?= requirements.lock
LOCK_VENV  ?= $(VENV)/.lock-venv
LOCK_EXTRA ?=

.PHONY: setup run test lint check-install bench ui clean lock

# (Re)create the project's virtualenv when pyproject.toml or the lock file changes: the pinned
# versions of requirements.lock, then romexp itself (editable, no dependency resolution); pip check
# fails when pyproject.toml needs a package the lock lacks (then: make lock).
$(STAMP): pyproject.toml $(LOCK)
	@test -n "$(PYTHON)" || { echo "romexp needs Python $(PY_MIN) or newer: no python3 found (make PYTHON=/path/to/python3.11)" >&2; exit 1; }
	@test -x $(BIN)/python || { $(PYTHON) -c "$(PY_CHECK)" && $(PYTHON) -m venv $(VENV); }
	@$(BIN)/python -c "$(PY_CHECK)"
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@$(BIN)/python -m pip check || { echo "$(LOCK) does not satisfy pyproject.toml: run 'make lock'"; exit 1; }
	@touch $(STAMP)

# Regenerate requirements.lock: a fresh venv gets romexp with its test extra (the newest versions
# pyproject.toml allows, plus LOCK_EXTRA), and pip freeze pins everything it installed.
lock:
	rm -rf $(LOCK_VENV)
	@$(PYTHON) -c "$(PY_CHECK)"
	$(PYTHON) -m venv $(LOCK_VENV)
	$(LOCK_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(LOCK_VENV)/bin/python -m pip install --quiet '.[test]' $(LOCK_EXTRA)
	{ echo "# romexp's pinned environment: make installs it (then romexp with --no-deps). Regenerate: make lock"; \
	  echo "# from pyproject.toml [test] on Python $$($(LOCK_VENV)/bin/python -c 'import platform; print(platform.python_version(), platform.system(), platform.machine())')$(if $(LOCK_EXTRA), + $(LOCK_EXTRA))"; \
	  $(LOCK_VENV)/bin/python -m pip freeze --exclude romexp --exclude pip; } > $(LOCK)
	rm -rf $(LOCK_VENV)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/romexp $(ARGS)

test: $(STAMP) lint check-install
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
