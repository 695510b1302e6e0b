"""The supported Python: pyproject says >= 3.11 (the lock pins numpy, scipy, pandas for >= 3.11), and
``make`` says so in one line before it creates a venv or runs pip."""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _old_python(tmp_path: Path) -> str:
    """A real Python 3.10 when one is installed, else a wrapper that reports 3.10."""
    for cand in [
        shutil.which("python3.10"),
        *sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.10*/bin/python3.10"))),
    ]:
        if cand and subprocess.run([cand, "-c", "pass"], capture_output=True).returncode == 0:
            return cand
    script = tmp_path / "old_python.py"  # runs `-c CODE` with sys.version_info of 3.10
    script.write_text(
        "import sys\n"
        "code = sys.argv[2]\n"
        "sys.argv = ['-c']\n"
        "sys.version_info = (3, 10, 13, 'final', 0)\n"
        "exec(compile(code, '<string>', 'exec'))\n"
    )
    fake = tmp_path / "python3.10"
    fake.write_text(f'#!/bin/sh\nexec {sys.executable} {script} "$@"\n')
    fake.chmod(0o755)
    return str(fake)


def test_pyproject_requires_the_python_the_lock_needs():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert meta["project"]["requires-python"] == ">=3.11"
    assert meta["tool"]["ruff"]["target-version"] == "py311"
    assert meta["tool"]["mypy"]["python_version"] == "3.11"
    lock = (REPO / "requirements.lock").read_text()
    assert "numpy==2.4" in lock or "numpy==" not in lock  # numpy >= 2.3 has no 3.10 wheels


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.cli
def test_make_refuses_an_old_python_in_one_line_before_pip(tmp_path):
    venv = tmp_path / "venv"
    r = subprocess.run(
        ["make", "-C", str(REPO), f"VENV={venv}", f"PYTHON={_old_python(tmp_path)}", "setup"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("romexp needs")]
    assert len(lines) == 1, r.stdout + r.stderr
    assert "Python 3.11 or newer" in lines[0] and "is Python 3.10" in lines[0] and "PYTHON=" in lines[0]
    assert "pip" not in r.stdout and not venv.exists()  # stopped before the venv and pip


def test_the_license_is_an_spdx_expression_with_its_file():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT" and meta["project"]["license-files"] == ["LICENSE"]
    assert any(r.startswith("setuptools>=77") for r in meta["build-system"]["requires"])  # PEP 639 support
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
