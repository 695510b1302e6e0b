"""romexp's pytest plugin (loaded by tests/conftest.py): the ``cli``/``slow`` markers of whole
modules, the golden test's refresh mode, and an audit of the tests' subprocesses and durations."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

# modules whose every test launches subprocesses (mixed modules mark their tests themselves)
CLI_MODULES = {
    "test_golden.py",
    "test_install.py",
    "test_reproducibility.py",
    "test_skill_app.py",
    "test_twin_cli.py",
    "test_job_faults.py",
    "test_store_concurrency.py",
}
REFRESH = "ROMEXP_REFRESH_GOLDEN"
AUDIT = os.environ.get("ROMEXP_TEST_AUDIT")  # a file: per test, its duration and subprocess launches


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in CLI_MODULES:
            item.add_marker(pytest.mark.cli)
        if item.get_closest_marker("cli") is not None:
            item.add_marker(pytest.mark.slow)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In refresh mode the golden test rewrites its file and compares it with itself: report it as
    skipped (with what it did), never as passed."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get(REFRESH) and item.path.name == "test_golden.py" and report.when == "call" and report.passed:
        report.outcome = "skipped"
        report.longrepr = (
            str(item.path),
            item.location[1] or 0,
            f"{REFRESH}=1: the golden file was rewritten, not checked",
        )


if AUDIT:  # ROMEXP_TEST_AUDIT=<file>: which tests launch Python/romexp subprocesses and how long they take

    @pytest.fixture(autouse=True)
    def _audit(request, monkeypatch):
        launches: list[str] = []
        real = subprocess.Popen.__init__

        def spy(self, args, *a, **kw):
            first = str(args[0] if isinstance(args, (list, tuple)) else args).split()[0]
            if Path(first).name.startswith(("romexp", "python")) or first == sys.executable:
                launches.append(first)
            real(self, args, *a, **kw)

        monkeypatch.setattr(subprocess.Popen, "__init__", spy)
        t0 = time.perf_counter()
        yield
        with open(AUDIT, "a") as f:
            f.write(json.dumps({"id": request.node.nodeid, "s": time.perf_counter() - t0, "cli": len(launches)}) + "\n")
