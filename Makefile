# Quick start: `make run` (set up, run the default experiment), `make test` (set up, lint, build the
# docs, check the installed wheel, run all the tests), `make test-fast` (the tests not marked slow).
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
RAY_LOCK  := ray-requirements.lock
RAY_STAMP := $(VENV)/.ray-stamp
LOCK_VENV  ?= $(VENV)/.lock-venv
LOCK_EXTRA ?=

.PHONY: setup run test test-fast test-cluster ray lint docs check-install bench ui ui-check clean lock ble ble-setup ble-own test-ble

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
	@out=$$($(BIN)/python -m pip check 2>&1 | grep -v -e '^hydra-ray-launcher ' -e '^No broken requirements'); \
	  test -z "$$out" || { echo "$$out"; echo "$(LOCK) does not satisfy pyproject.toml: run 'make lock'"; exit 1; }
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

test: $(STAMP) $(RAY_STAMP) lint docs check-install
	$(BIN)/python -m pytest -q $(ARGS)

# Ray (hydra/launcher=ray, tests/cluster/test_ray.py): the pins of $(RAY_LOCK) on top of the project's
# environment, --no-deps (the file says why); pip check above ignores hydra-ray-launcher's stale metadata
$(RAY_STAMP): $(STAMP) $(RAY_LOCK)
	$(BIN)/python -m pip install --quiet --no-deps -r $(RAY_LOCK)
	@touch $(RAY_STAMP)

ray: $(RAY_STAMP)

# the inner loop: no test marked slow (every cli test, which launches romexp in a subprocess, is slow)
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" $(ARGS)

# Sweeps on a real cluster engine, started and stopped by the tests: a single-node SLURM cluster
# (tests/cluster/slurm_local.sh; needs Debian's slurm-wlm and munge) and an MLflow server (docs/cluster.md).
test-cluster: $(STAMP)
	ROMEXP_CLUSTER_TESTS=1 $(BIN)/python -m pytest -q tests/cluster $(ARGS)

# ruff (lint rules and formatting) and mypy, configured in pyproject.toml; mypy's cache is .mypy_cache.
lint: $(STAMP)
	$(BIN)/ruff check romexp hydra_plugins tests benchmarks scripts
	$(BIN)/ruff format --check romexp hydra_plugins tests benchmarks scripts
	$(BIN)/mypy romexp hydra_plugins

# The documentation (docs/, mkdocs.yml; the API reference from the docstrings) built into site/
# with warnings as errors. Its tools are pinned in requirements-docs.lock (what requirements.lock
# does not already pin) and installed into .venv once (a stamp, like setup's).
DOCS_LOCK  ?= requirements-docs.lock
DOCS_STAMP := $(VENV)/.docs-stamp

$(DOCS_STAMP): $(STAMP) $(DOCS_LOCK)
	$(BIN)/python -m pip install --quiet -r $(DOCS_LOCK) -c $(LOCK)
	@touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# The wheel of this checkout in a fresh venv (deps from the package index and pip's cache),
# run from an unrelated directory: --help of both commands, a tiny run, a user's component.
check-install: $(STAMP)
	ROMEXP_CHECK_INSTALL=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_install.py

bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py $(ARGS)
	$(BIN)/python benchmarks/fit_timing.py
	$(BIN)/python benchmarks/fit_cache.py
	$(BIN)/python benchmarks/navigator_timing.py

ui: $(STAMP)
	$(BIN)/mlflow ui --backend-store-uri sqlite:///$(CURDIR)/outputs/mlflow.db --port 5000

# The MLflow UI as a user sees it, in headless Chromium (scripts/ui_check.py; not part of make test
# or CI): a tiny sweep's store (outputs/ui-check/store, kept for the next check), mlflow server on
# UI_PORT, the runs view, the sweeps view and a run's charts at 1600 and 1440 px; screenshots and
# findings.json in outputs/ui-check, exit 1 when a check fails. Playwright lives in its own venv;
# the browser is the system's Chromium when there is one (apt-get install chromium), else Playwright's.
UI_VENV   ?= .ui-venv
UI_STAMP  := $(UI_VENV)/.installed-stamp
UI_PORT   ?= 5719
PLAYWRIGHT ?= playwright==1.66.1

$(UI_STAMP):
	@test -x $(UI_VENV)/bin/python || $(PYTHON) -m venv $(UI_VENV)
	$(UI_VENV)/bin/python -m pip install --quiet $(PLAYWRIGHT)
	@command -v chromium >/dev/null 2>&1 || command -v chromium-headless-shell >/dev/null 2>&1 || $(UI_VENV)/bin/playwright install chromium
	@touch $(UI_STAMP)

ui-check: $(STAMP) $(UI_STAMP)
	$(UI_VENV)/bin/python scripts/ui_check.py --bin $(BIN) --port $(UI_PORT) $(ARGS)

clean:
	rm -rf site outputs/runs outputs/multirun .pytest_cache .mypy_cache .ruff_cache

# The Balloon Learning Environment (BLE 1.0.1) in its own virtualenv (it pins numpy 1.24 and
# TensorFlow 2.13): the pinned versions of ble-requirements.lock, and a .pth file that loads
# romexp/ble/py311_shim.py (BLE 1.0.1 on Python 3.11) before BLE is imported. `make ble` then
# flies romexp's navigator and BLE's StationSeeker and Perciatelli44 on BLE_SEEDS and prints the
# table (romexp-ble --help for the options; ARGS are passed on, e.g. ARGS="experiment=ble").
BLE_VENV   ?= .ble-venv
BLE_STAMP  := $(BLE_VENV)/.installed-stamp
BLE_LOCK   ?= ble-requirements.lock
BLE_SEEDS  ?= 1000-1009
BLE_WORKERS ?= 2
BLE_OUT    ?= outputs/ble/ble_$(BLE_SEEDS).json

$(BLE_STAMP): $(BLE_LOCK)
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || { echo "make ble: BLE 1.0.1 needs Python 3.11 (PYTHON=$(PYTHON)); set PYTHON=/path/to/python3.11"; exit 1; }
	@test -x $(BLE_VENV)/bin/python || $(PYTHON) -m venv $(BLE_VENV)
	$(BLE_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(BLE_VENV)/bin/python -m pip install --quiet -r $(BLE_LOCK)
	@echo 'import runpy; runpy.run_path("$(CURDIR)/romexp/ble/py311_shim.py")' > "$$($(BLE_VENV)/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/zz_romexp_ble_shim.pth"
	@touch $(BLE_STAMP)

ble-setup: $(STAMP) $(BLE_STAMP)

ble: ble-setup
	$(BIN)/romexp-ble --seeds $(BLE_SEEDS) --workers $(BLE_WORKERS) --out $(BLE_OUT) $(ARGS)

# romexp's own simulator in BLE's terms, without BLE's virtualenv: each seed started where, when and
# how BLE started it, its forecast error continuous in altitude from BLE's recorded draws
# (benchmarks/results/ble_runs/starts.json, seeds 1000-1049), exact drift measurements, rates by
# pressure x sun; STRATO_DIR holds the seeds' episodes (the strato set: 1000-1019)
STRATO_DIR ?= $(or $(ROMEXP_STRATO_DIR),$(HOME)/.local/share/romexp/strato)
BLE_OWN_SEEDS ?= 1000-1019
BLE_OWN_OUT ?= outputs/ble/own_$(BLE_OWN_SEEDS).json
ble-own: $(STAMP)
	$(BIN)/romexp-ble --sim romexp --data $(STRATO_DIR) --starts benchmarks/results/ble_runs/starts.json \
	  --truth continuous --seeds $(BLE_OWN_SEEDS) --agents romexp,stay,greedy --workers $(BLE_WORKERS) \
	  --out $(BLE_OWN_OUT) $(ARGS)

# BLE's tests of the bridge (they skip without BLE's virtualenv; this target builds it first)
test-ble: ble-setup
	ROMEXP_BLE_PYTHON=$(CURDIR)/$(BLE_VENV)/bin/python $(BIN)/python -m pytest -q tests/ble $(ARGS)
