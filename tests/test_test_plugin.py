"""The test suite's own plugin (tests/helpers/plugin.py): markers and the golden refresh mode."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


@pytest.fixture(autouse=True)
def _helpers_importable(monkeypatch):
    """The inner runs are subprocesses (in-process, their test_golden / test_install modules would
    collide with the suite's own modules of those names): they import helpers.plugin from tests/."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH", "")) if p))


GOLDEN_LIKE = """
def test_writes_and_compares_with_itself():
    assert True
"""


def test_golden_refresh_mode_reports_skipped_not_passed(pytester, monkeypatch):
    pytester.makepyfile(test_golden=GOLDEN_LIKE)
    monkeypatch.setenv("ROMEXP_REFRESH_GOLDEN", "1")
    res = pytester.runpytest_subprocess("-p", "helpers.plugin", "-rs")
    res.assert_outcomes(skipped=1)
    res.stdout.fnmatch_lines(["*ROMEXP_REFRESH_GOLDEN=1: the golden file was rewritten, not checked*"])
    monkeypatch.delenv("ROMEXP_REFRESH_GOLDEN")
    pytester.runpytest_subprocess("-p", "helpers.plugin").assert_outcomes(passed=1)  # a normal run checks


def test_cli_modules_and_cli_tests_are_slow(pytester):
    pytester.makepyfile(
        test_install="def test_a():\n    pass\n",
        test_mixed="import pytest\n\n@pytest.mark.cli\ndef test_b():\n    pass\n\ndef test_c():\n    pass\n",
    )
    pytester.makeini("[pytest]\nmarkers =\n    slow: x\n    cli: y\n")
    res = pytester.runpytest_subprocess("-p", "helpers.plugin", "-m", "not slow", "-q")
    res.assert_outcomes(passed=1, deselected=2)  # only test_c
    res = pytester.runpytest_subprocess("-p", "helpers.plugin", "-m", "cli", "-q")
    res.assert_outcomes(passed=2, deselected=1)


@pytest.mark.parametrize("marker", ["slow", "cli"])
def test_markers_are_registered(pytestconfig, marker):
    assert any(line.startswith(f"{marker}:") for line in pytestconfig.getini("markers"))
