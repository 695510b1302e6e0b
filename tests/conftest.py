"""Fixtures shared by the tests, and romexp's pytest plugin (``helpers.plugin``: the ``slow``/``cli``
markers of whole modules, the golden test's refresh mode). The builders themselves live in
``tests/helpers`` (``helpers.models``, ...): a test module imports helpers, never another test
module or this file.

Markers (registered in pyproject.toml): ``cli`` = the test launches a romexp command (or another
Python) in a subprocess; ``slow`` = it takes long here (every ``cli`` test is also ``slow``).
``make test-fast`` runs ``pytest -m "not slow"``; ``make test`` runs everything.
"""

from __future__ import annotations

import pytest

from helpers.models import small_grid, smooth_orthonormal_basis

pytest_plugins = ("helpers.plugin", "pytester")


@pytest.fixture
def grid():
    return small_grid()


@pytest.fixture
def basis(grid):
    return smooth_orthonormal_basis(grid, r=6)
