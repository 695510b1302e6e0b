"""Fixtures shared by the tests, and romexp's pytest plugin (``helpers.plugin``: the ``slow``/``cli``
markers of whole modules, the golden test's refresh mode). The builders themselves live in
``tests/helpers`` (``helpers.models``, ...): a test module imports helpers, never another test
module or this file.

Markers (registered in pyproject.toml): ``cli`` = the test launches a romexp command (or another
Python) in a subprocess; ``slow`` = it takes long here (every ``cli`` test is also ``slow``).
``make test-fast`` runs ``pytest -m "not slow"``; ``make test`` runs everything.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from helpers.models import small_grid, smooth_orthonormal_basis

pytest_plugins = ("helpers.plugin", "pytester")

# The strato set of this machine's checkouts (../shared/data/strato beside the repository) for the
# tests that read it, unless $ROMEXP_STRATO_DIR names another; romexp itself looks only at data.dir,
# $ROMEXP_STRATO_DIR and the user data directory (docs/paths.md).
_SHARED_STRATO = Path(__file__).resolve().parents[2] / "shared" / "data" / "strato"
if not os.environ.get("ROMEXP_STRATO_DIR") and _SHARED_STRATO.is_dir():
    os.environ["ROMEXP_STRATO_DIR"] = str(_SHARED_STRATO)


@pytest.fixture
def grid():
    return small_grid()


@pytest.fixture
def basis(grid):
    return smooth_orthonormal_basis(grid, r=6)
