"""What a run needs to be reproduced later: package versions, the kernel path, the source.

``environment_text()`` lists every installed distribution but romexp as ``name==version`` (the
format of ``pip freeze`` and of requirements.lock, so ``pip install -r environment.txt``
rebuilds it), with the Python version, platform and kernel path as comments on top; a run
logs it as the artifact ``environment.txt``. ``version_tags()`` gives the key packages as
tags ``romexp.version.<package>`` (filterable in the UI). ``kernel_tag()`` says which
implementation of the compiled kernels ran: ``romexp.kernels.info()`` (numba, or the same
source as plain Python; results differ by round-off). ``source_tags()`` are MLflow's standard
tags ``mlflow.source.name``, ``mlflow.source.type``, ``mlflow.source.git.commit``,
``mlflow.user`` that fill the Source and User columns of the runs table.
"""

from __future__ import annotations

import functools
import getpass
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from romexp.kernels import kernel_tag

KEY_PACKAGES = (
    "romexp",
    "numpy",
    "scipy",
    "casadi",
    "filterpy",
    "xarray",
    "pandas",
    "hydra-core",
    "mlflow",
    "numba",
    "scikit-learn",
    "opinf",
    "pydmd",
)
"""Packages whose versions are tags of every run (the ones installed; the others are skipped)."""


@functools.lru_cache(maxsize=1)
def _distributions() -> tuple[tuple[str, str], ...]:
    seen: dict[str, str] = {}
    for d in metadata.distributions():
        name = (d.metadata["Name"] or "").strip()
        if name and name.lower() not in seen:
            seen[name.lower()] = f"{name}=={d.version}"
    return tuple(sorted(seen.items()))


def package_versions() -> dict[str, str]:
    """{normalized name: version} of every installed distribution."""
    return {k: v.split("==", 1)[1] for k, v in _distributions()}


def environment_text() -> str:
    """Python, platform, kernel path and one ``name==version`` line per installed distribution."""
    head = [
        f"# python {platform.python_version()} ({sys.executable})",
        f"# platform {platform.platform()}",
        f"# kernels {kernel_tag()}",
    ]
    pins = [line for name, line in _distributions() if name != "romexp"]  # romexp itself: the git commit
    return "\n".join(head + pins) + "\n"


def version_tags() -> dict[str, str]:
    return dict(_version_tags())


@functools.lru_cache(maxsize=1)
def _version_tags() -> tuple[tuple[str, str], ...]:  # once per process, like _distributions
    versions = package_versions()
    return tuple((f"romexp.version.{p}", versions[p]) for p in KEY_PACKAGES if p in versions)


@functools.lru_cache(maxsize=1)
def git_commit(path: str | None = None) -> str:
    try:
        return (
            subprocess.run(
                ["git", "rev-parse", "HEAD"],
                cwd=path or Path(__file__).parent,
                capture_output=True,
                text=True,
                timeout=5,
            ).stdout.strip()
            or "unknown"
        )
    except Exception:
        return "unknown"


def _user() -> str:
    try:
        return getpass.getuser()
    except Exception:  # no passwd entry (containers)
        return os.environ.get("USER", "unknown")


def source_tags() -> dict[str, str]:
    """MLflow's standard source tags: the command (``romexp``), LOCAL, the git commit, the user."""
    prog = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    prog = prog if prog.startswith("romexp") else "romexp"  # the command, also in a launcher's worker process
    tags = {"mlflow.source.name": prog, "mlflow.source.type": "LOCAL", "mlflow.user": _user()}
    commit = git_commit()
    if commit != "unknown":
        tags["mlflow.source.git.commit"] = commit
    return tags
