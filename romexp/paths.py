"""Where romexp reads and writes: the ``paths`` config group's roots (docs/paths.md).

- ``paths.data_dir``: data sets romexp reads and does not make (the strato set is
  ``${paths.data_dir}/strato``): ``$ROMEXP_DATA_DIR``, else the user data directory
  (``$XDG_DATA_HOME/romexp``, default ``~/.local/share/romexp``).
- ``paths.cache_dir``: data romexp generates and reuses (the built-in Navier-Stokes sets, 40-150 s
  each): ``$ROMEXP_CACHE_DIR``, else the user cache directory (``$XDG_CACHE_HOME/romexp``, default
  ``~/.cache/romexp``), the same for every working directory.
- ``paths.output_dir``: runs, sweeps and the MLflow store: ``$ROMEXP_OUTPUT_DIR``, else ``outputs``
  under the directory romexp is started from.

- the user's config directories (``user_conf_dirs``): every directory of ``$ROMEXP_CONF_DIR``
  (several joined by ``os.pathsep``), then ``conf/`` of the directory romexp is started from;
  they are searched after the package's own ``romexp/conf`` (the Hydra search path plugin in
  ``hydra_plugins/romexp_searchpath``), so a preset or component dropped there is an option.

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
ENV_CONF = "ROMEXP_CONF_DIR"
CONF_DIR = Path(__file__).resolve().parent / "conf"  # the package's configs (romexp/conf)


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


# -- the user's config directories (docs/configuration.md: your own config directory) -----------
def user_conf_dirs(cwd: str | os.PathLike | None = None) -> list[Path]:
    """The config directories searched after the package's ``romexp/conf``: each directory of
    ``$ROMEXP_CONF_DIR`` (``os.pathsep``-separated, ``~`` expanded, made absolute), then ``conf/``
    of ``cwd`` (default: the current working directory) when it is a directory. A directory is
    listed once; the package's own ``conf`` is never one of them.

    Raises ``ConfigError`` when an entry of ``$ROMEXP_CONF_DIR`` is not a directory, or when a
    file of a user directory has the name of an option romexp ships (``planner/sqp.yaml``: the
    package's option would win, the user's file would be silently ignored)."""
    from romexp.errors import ConfigError

    dirs: list[Path] = []
    for entry in os.environ.get(ENV_CONF, "").split(os.pathsep):
        if not entry.strip():
            continue
        d = Path(os.path.expanduser(entry.strip())).resolve()
        if not d.is_dir():
            raise ConfigError(
                f"{ENV_CONF}: {entry} is not a directory; create it or point {ENV_CONF} at your config directory"
            )
        dirs.append(d)
    local = (Path(cwd) if cwd is not None else Path.cwd()).resolve() / "conf"
    if local.is_dir():
        dirs.append(local)
    out: list[Path] = []
    for d in dirs:
        if d not in out and d != CONF_DIR:
            out.append(d)
    for d in out:
        _check_no_shadowing(d)
    return out


def _check_no_shadowing(d: Path) -> None:
    """A group option of ``d`` (``<group>/<name>.yaml``) with the name of a shipped one: ConfigError."""
    from romexp.errors import ConfigError

    for f in sorted(d.rglob("*.y*ml")):
        rel = f.relative_to(d)
        if len(rel.parts) < 2 or f.suffix not in (".yaml", ".yml"):
            continue  # a file at the top is no option (the primary config is the package's)
        shipped = CONF_DIR / rel.with_suffix(".yaml")
        if shipped.is_file():
            group, name = rel.parent.as_posix(), rel.stem
            raise ConfigError(
                f"{f}: {group}={name} is an option romexp ships, which wins over this file; "
                f"rename it (e.g. {group}/my_{name}{f.suffix}) and choose {group}=my_{name}"
            )


def is_romexp_search_path(paths: list[str]) -> bool:
    """Whether a Hydra search path (its entries' ``path`` strings) holds romexp's own configs
    (``romexp/conf`` as a directory, ``file://`` or ``pkg://romexp.conf``): the user's config
    directories are added to romexp's applications only, not to any other Hydra app."""
    for p in paths:
        if p.startswith("pkg://"):
            if p[len("pkg://") :].replace("/", ".").rstrip(".") == "romexp.conf":
                return True
            continue
        p = p.removeprefix("file://")
        if "://" in p:
            continue
        if Path(p).resolve().parts[-2:] == ("romexp", "conf"):  # this package's or a checkout's
            return True
    return False
