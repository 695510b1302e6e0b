"""Where romexp reads and writes: the ``paths`` config group's roots (docs/paths.md).

- ``paths.data_dir``: data sets romexp reads and does not make (the strato set is
  ``${paths.data_dir}/strato``): ``$ROMEXP_DATA_DIR``, else the user data directory
  (``$XDG_DATA_HOME/romexp``, default ``~/.local/share/romexp``).
- ``paths.cache_dir``: data romexp generates and reuses (the built-in Navier-Stokes sets, 40-150 s
  each): ``$ROMEXP_CACHE_DIR``, else the user cache directory (``$XDG_CACHE_HOME/romexp``, default
  ``~/.cache/romexp``), the same for every working directory.
- ``paths.output_dir``: runs, sweeps and the MLflow store: ``$ROMEXP_OUTPUT_DIR``, else ``outputs``
  under the directory romexp is started from.

The user directories follow the XDG base directory rules on Linux (a relative or empty
``XDG_*`` variable is ignored), ``~/Library/Caches`` and ``~/Library/Application Support`` on
macOS and ``%LOCALAPPDATA%`` on Windows (what ``platformdirs`` gives, without the dependency).
The config reads them through the OmegaConf resolvers ``romexp.cache_dir`` and ``romexp.data_dir``
(registered when romexp is imported).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

APP = "romexp"
ENV_CACHE = "ROMEXP_CACHE_DIR"
ENV_DATA = "ROMEXP_DATA_DIR"
ENV_OUTPUT = "ROMEXP_OUTPUT_DIR"


def _xdg(var: str, fallback: str) -> Path:
    value = os.environ.get(var, "")
    base = Path(value) if value and os.path.isabs(value) else Path.home() / fallback
    return base / APP


def user_cache_dir() -> Path:
    """The per-user cache directory of romexp (not created here)."""
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / APP
    if os.name == "nt":
        return Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local") / APP / "Cache"
    return _xdg("XDG_CACHE_HOME", ".cache")


def user_data_dir() -> Path:
    """The per-user data directory of romexp (not created here)."""
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support" / APP
    if os.name == "nt":
        return Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local") / APP
    return _xdg("XDG_DATA_HOME", os.path.join(".local", "share"))


def _env_or(var: str, default: Path) -> str:
    value = os.environ.get(var, "")
    return str(Path(os.path.expanduser(value)).resolve()) if value else str(default)


def cache_dir() -> str:
    """``$ROMEXP_CACHE_DIR`` (made absolute), else ``user_cache_dir()``."""
    return _env_or(ENV_CACHE, user_cache_dir())


def data_dir() -> str:
    """``$ROMEXP_DATA_DIR`` (made absolute), else ``user_data_dir()``."""
    return _env_or(ENV_DATA, user_data_dir())


def register_resolvers() -> None:
    """``${romexp.cache_dir:}`` and ``${romexp.data_dir:}`` for the configs (idempotent)."""
    from omegaconf import OmegaConf

    for name, fn in (("romexp.cache_dir", cache_dir), ("romexp.data_dir", data_dir)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)
