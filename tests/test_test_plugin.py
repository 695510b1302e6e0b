"""The test suite's own plugin (tests/helpers/plugin.py): markers and the golden refresh mode."""

from __future__ import annotations

import pytest

GOLDEN_LIKE = """
def test_writes_and_compares_with_itself():
    assert True
"""


def test_golden_refresh_mode_reports_skipped_not_passed(pytester, monkeypatch):
    pytester.makepyfile(test_golden=GOLDEN_LIKE)
    monkeypatch.setenv("ROMEXP_REFRESH_GOLDEN", "1")
    res = pytester.runpytest("-p", "helpers.plugin", "-rs")
    res.assert_outcomes(skipped=1)
    res.stdout.fnmatch_lines(["*ROMEXP_REFRESH_GOLDEN=1: the golden file was rewritten, not checked*"])
    monkeypatch.delenv("ROMEXP_REFRESH_GOLDEN")
    pytester.runpytest("-p", "helpers.plugin").assert_outcomes(passed=1)  # a normal run checks


def test_cli_modules_and_cli_tests_are_slow(pytester):
    pytester.makepyfile(
        test_install="def test_a():\n    pass\n",
        test_mixed="import pytest\n\n@pytest.mark.cli\ndef test_b():\n    pass\n\ndef test_c():\n    pass\n",
    )
    pytester.makeini("[pytest]\nmarkers =\n    slow: x\n    cli: y\n")
    res = pytester.runpytest("-p", "helpers.plugin", "-m", "not slow", "-q")
    res.assert_outcomes(passed=1, deselected=2)  # only test_c
    res = pytester.runpytest("-p", "helpers.plugin", "-m", "cli", "-q")
    res.assert_outcomes(passed=2, deselected=1)


@pytest.mark.parametrize("marker", ["slow", "cli"])
def test_markers_are_registered(pytestconfig, marker):
    assert any(line.startswith(f"{marker}:") for line in pytestconfig.getini("markers"))
