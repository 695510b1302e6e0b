"""What the ``romexp`` commands print when something is wrong: one line and a hint, not a traceback.

- ``friendly_errors(task)``: a data or config error raised by a job (any
  ``romexp.errors.RomexpError``: ``DatasetError``, ``ERA5Error``, ``ConfigError``, ``ScenarioError``,
  ``TrackingStoreError``, ...) becomes ``SystemExit("romexp: <message>\\nhint: ...")``, exit code 1;
  with ``HYDRA_FULL_ERROR=1`` it is raised as is (full traceback).
- ``check_overrides(argv, conf_dir)``: before Hydra composes anything, a group or option
  that does not exist (``planer=rti``, ``planner=sqpp``) is reported with the nearest valid
  name (difflib) instead of Hydra's ``+planer=rti`` hint. Options are looked up in the
  package's configs, in the user's config directories (``$ROMEXP_CONF_DIR``, ``./conf``:
  ``romexp.paths.user_conf_dirs``) and in every ``hydra.searchpath`` / ``--config-dir`` directory
  given on the command line; when a source cannot be read here the check stands aside for Hydra's.
- ``run_cli(hydra_main, conf_dir, app)``: the console-script entry: installs the signal
  handlers (``romexp.interrupts``), runs the checks and the Hydra app, ends any MLflow run the
  process left open (a sweep's parent: KILLED after an interrupt, FAILED after an error that
  stopped the sweep before or between its jobs) and exits 130 (SIGINT) / 143 (SIGTERM).
"""

from __future__ import annotations

import atexit
import difflib
import functools
import os
import sys
from pathlib import Path

from romexp import interrupts
from romexp.errors import ConfigError, hint_for
from romexp.paths import user_conf_dirs

FULL = "HYDRA_FULL_ERROR=1 shows the traceback"
_REGISTERED: list = []


def user_message(exc: BaseException, app: str = "romexp") -> str | None:
    """'<app>: <one line>\\nhint: ...' for a ``RomexpError`` (its own ``hint`` attribute when it
    has one, else the hint by its type, ``romexp.errors.HINTS``), else None."""
    hint = hint_for(exc)
    if hint is None:
        return None
    hint = getattr(exc, "hint", None) or hint  # an error may carry its own hint (StratoError)
    line = " ".join(str(exc).split()) or type(exc).__name__
    return f"{app}: {line}\nhint: {hint}; {FULL}"


def friendly_errors(task=None, *, app: str = "romexp"):
    """Decorate a Hydra task function: user errors exit with one line (module docstring)."""
    if task is None:
        return functools.partial(friendly_errors, app=app)

    @functools.wraps(task)
    def wrapped(cfg):
        try:
            return task(cfg)
        except Exception as exc:
            interrupts.check(exc)  # an error caused by Ctrl-C is the interrupt
            msg = user_message(exc, app)
            if msg is None or os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            raise SystemExit(msg) from exc

    return wrapped


# -- overrides ---------------------------------------------------------------------------------
_VALUE_FLAGS = {
    "-cd",
    "--config-dir",
    "-cp",
    "--config-path",
    "-cn",
    "--config-name",
    "-p",
    "--package",
    "-c",
    "--cfg",
    "--experimental-rerun",
    "-i",
    "--info",
}


def _sources(tokens: list[str], conf_dir: Path) -> list[Path] | None:
    """Config directories Hydra will read (package first); None when one cannot be resolved here."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    dirs = [Path(conf_dir), *user_conf_dirs()]
    for i, tok in enumerate(tokens):
        if tok in ("-cd", "--config-dir") and i + 1 < len(tokens):
            dirs.append(Path(tokens[i + 1]))
        elif tok.startswith("--config-dir="):
            dirs.append(Path(tok.split("=", 1)[1]))
        elif tok.startswith(("hydra.searchpath=", "++hydra.searchpath=", "+hydra.searchpath=")):
            entries = OverridesParser.create().parse_override(tok).value() or []
            for e in entries if isinstance(entries, list) else [entries]:
                e = str(e)
                if e.startswith("file://"):
                    dirs.append(Path(e[len("file://") :]))
                elif e.startswith("pkg://"):
                    try:
                        from importlib.resources import files

                        dirs.append(Path(str(files(e[len("pkg://") :].replace("/", ".")))))
                    except Exception:
                        return None
                else:
                    return None
    return dirs


def _groups(dirs: list[Path]) -> dict[str, set[str]]:
    """group path ('planner', 'a/b') -> option names, over all directories."""
    out: dict[str, set[str]] = {}
    for d in dirs:
        if not d.is_dir():
            continue
        for sub in d.rglob("*"):
            if sub.is_dir() and not sub.name.startswith((".", "_")):
                g = sub.relative_to(d).as_posix()
                out.setdefault(g, set()).update(p.stem for p in sub.glob("*.yaml"))
                out[g].update(p.stem for p in sub.glob("*.yml"))
    return out


def _values(override) -> list[str]:
    """The option names a group override selects ([] when they cannot be listed: glob, null, ${...})."""
    if override.is_sweep_override():
        try:
            vals = list(override.sweep_string_iterator())
        except Exception:  # glob(...) needs Hydra's config loader: leave it to Hydra
            return []
    else:
        v = override.value()
        vals = [] if v is None or not isinstance(v, str) else [v]
    return [v for v in vals if "${" not in v and v != "null"]


def _nearest(name: str, candidates) -> str | None:
    m = difflib.get_close_matches(name, sorted(candidates), n=1, cutoff=0.6)
    return m[0] if m else None


def check_overrides(
    argv: list[str], conf_dir: str | os.PathLike, config_name: str = "config", app: str = "romexp"
) -> None:
    """Raise SystemExit with one line (+ hint) for a group or option that does not exist."""
    if any(
        t in ("-cp", "--config-path", "-cn", "--config-name", "--shell-completion", "-sc")
        or t.startswith(("--config-path=", "--config-name="))
        for t in argv
    ):
        return  # another primary config: Hydra's own checks
    from hydra.core.override_parser.overrides_parser import OverridesParser

    tokens, skip = [], False
    for tok in argv:
        if skip:
            skip = False
        elif tok in _VALUE_FLAGS:
            skip = tok not in ("-i", "--info", "-c", "--cfg")  # --cfg/--info values carry no '='
        elif not tok.startswith("-") and "=" in tok:
            tokens.append(tok)
    if not tokens:
        return
    try:
        dirs = _sources(argv, Path(conf_dir))
        parsed = OverridesParser.create().parse_overrides(tokens)
    except Exception:  # a syntax error: Hydra reports it
        return
    if dirs is None:
        return
    groups = _groups(dirs)
    keys, choices = _primary(Path(conf_dir), config_name)
    choices.update({o.key_or_group: _values(o) for o in parsed if o.key_or_group in groups and not o.package})
    # a preset may change the choices (experiment, benchmark, and the strato_config options of a benchmark)
    presets = any(o.key_or_group in ("experiment", "benchmark", "strato_config") for o in parsed)
    for o, tok in zip(parsed, tokens):
        key = o.key_or_group
        if o.is_delete() or key.split(".")[0].split("/")[0] == "hydra":
            continue
        if key in groups:
            for v in _values(o):
                if v not in groups[key]:
                    near = _nearest(v, groups[key])
                    raise SystemExit(
                        f"{app}: {tok}: no option '{v}' in group {key}"
                        + (f"; did you mean {key}={near}?" if near else "")
                        + f"\nhint: the options of {key}: {', '.join(sorted(groups[key]))}"
                    )
            continue
        if o.is_add() or o.is_force_add():  # a new key: the typed-config check names a wrong one
            continue
        head, _, rest = key.partition(".")
        if head in groups and rest and not presets:
            _check_group_key(tok, head, rest.split(".")[0], choices.get(head, []), dirs, app)
        if head in keys or head in groups:
            continue
        near = _nearest(head, [*groups, *keys])
        value = tok.split("=", 1)[1]
        top = sorted(g for g in groups if "/" not in g)
        raise SystemExit(
            f"{app}: {tok}: '{head}' is neither a config group nor a key"
            + (
                f"; did you mean {near}{'.' + rest if rest else ''}={value}?"
                if near
                else f" (to add a new key: +{tok})"
            )
            + f"\nhint: groups: {', '.join(top)}; keys: {', '.join(sorted(keys - {'hydra'}))}"
        )


def _primary(conf_dir: Path, name: str, depth: int = 0) -> tuple[set[str], dict[str, list[str]]]:
    """Root keys and default group choices of a primary config, through the root configs its
    defaults list includes (``skill.yaml``: ``- config``)."""
    from omegaconf import DictConfig, OmegaConf

    node = OmegaConf.load(conf_dir / f"{name}.yaml")
    assert isinstance(node, DictConfig), f"{name}.yaml: a primary config is a mapping"
    keys: set[str] = {"hydra"}
    choices: dict[str, list[str]] = {}
    for d in node.get("defaults", []) or []:
        if isinstance(d, str) and d != "_self_" and depth < 5 and (conf_dir / f"{d}.yaml").is_file():
            k, c = _primary(conf_dir, d, depth + 1)
            keys |= k
            choices.update(c)
        elif OmegaConf.is_dict(d) or isinstance(d, dict):
            choices.update({str(g): [str(v)] for g, v in d.items()})
    keys |= {str(k) for k in node if k != "defaults"}
    return keys, choices


def _option_keys(group: str, opt: str, dirs: list[Path], depth: int = 0) -> set[str] | None:
    """The keys an option of ``group`` gives: its own and, through its defaults list, those of the
    same group's options it extends (``- dp``) and the names of its sub-groups (``- cost: quadratic``
    gives the key ``cost``); None when it cannot be read here (then Hydra checks)."""
    from omegaconf import DictConfig, OmegaConf

    path = next((d / group / f"{opt}.yaml" for d in dirs if (d / group / f"{opt}.yaml").is_file()), None)
    node = OmegaConf.load(path) if path is not None and depth < 5 else None
    if not isinstance(node, DictConfig):
        return None
    keys = {str(k) for k in node if k != "defaults"}
    for entry in node.get("defaults", []) or []:
        if entry == "_self_":
            continue
        if isinstance(entry, str):  # another option of the same group
            more = _option_keys(group, entry, dirs, depth + 1)
            if more is None:
                return None
            keys |= more
        elif OmegaConf.is_dict(entry) and len(entry) == 1:
            name = str(next(iter(entry))).removeprefix("override ")
            if name.startswith("/"):  # another group, placed by its own package: leave it to Hydra
                return None
            sub, _, package = name.partition("@")
            keys.add((package or sub).split(".")[0])
        else:
            return None
    return keys


def _check_group_key(tok: str, group: str, key: str, options: list[str], dirs: list[Path], app: str) -> None:
    """``planner.horizn_h=1``: a key that none of the group's chosen options has (an option's
    defaults list is followed, ``_option_keys``)."""
    known: set[str] = set()
    for opt in options:
        keys = _option_keys(group, opt, dirs)
        if keys is None:
            return
        known |= keys
    if not known or key in known or (key.startswith("_") and key.endswith("_")):  # _target_, _convert_
        return
    from romexp.configcheck import renamed_key

    new = renamed_key(key, known)
    if new is not None:
        value = tok.split("=", 1)[1]
        raise SystemExit(
            f"{app}: {tok}: {group} ({', '.join(options)}) renamed '{key}' to '{new}'; write {group}.{new}={value}"
            + f"\nhint: the keys of {group}: {', '.join(sorted(known))}"
        )
    near = _nearest(key, known)
    raise SystemExit(
        f"{app}: {tok}: {group} ({', '.join(options)}) has no key '{key}'"
        + (f"; did you mean {group}.{near}?" if near else f" (to add one: +{tok})")
        + f"\nhint: the keys of {group}: {', '.join(sorted(known))}"
    )


# -- the console script ------------------------------------------------------------------------
def _end_open_runs(status: str, reason: str) -> list[str]:
    tracker_mod = sys.modules.get("romexp.tracking.mlflow_tracker")
    return tracker_mod.end_open_runs(status, reason) if tracker_mod else []


def _exit_reason(exc: SystemExit) -> str:
    ctx = exc.__context__ or exc.__cause__  # Hydra's sys.exit(1) inside its `except` keeps the error
    if ctx is not None and not isinstance(ctx, SystemExit):
        return f"{type(ctx).__name__}: {ctx}"
    return str(exc.code) if isinstance(exc.code, str) else f"exit status {exc.code}"


def run_cli(hydra_main, conf_dir: str | os.PathLike, app: str = "romexp", config_name: str = "config") -> None:
    """Run a ``@hydra.main`` function as a console script (module docstring)."""
    if interrupts.install() and _fast_exit not in _REGISTERED:
        atexit.register(_fast_exit)
        _REGISTERED.append(_fast_exit)
    try:
        try:
            user_conf_dirs()  # $ROMEXP_CONF_DIR not a directory, a user file shadowed: one line
        except ConfigError as exc:
            raise SystemExit(user_message(exc, app)) from exc
        check_overrides(sys.argv[1:], conf_dir, config_name, app)
        hydra_main()
    except KeyboardInterrupt as exc:
        _stop(exc, app)
    except SystemExit as exc:
        if interrupts.pending() is not None:
            _stop(exc, app)
        if exc.code not in (0, None):
            _end_open_runs("FAILED", _exit_reason(exc))
        raise
    except BaseException as exc:
        if interrupts.pending() is not None:
            _stop(exc, app)
        _end_open_runs("FAILED", f"{type(exc).__name__}: {exc}")
        raise


def _fast_exit() -> None:
    """At exit (the first atexit handler registered, so the last to run): skip the interpreter's
    final garbage collections, which walk the whole heap (MLflow, SQLAlchemy, pandas: seconds on
    a loaded machine, after an interrupt as after a finished run). Objects are still released
    by reference counting; only cyclic garbage is left to the OS."""
    import gc

    gc.disable()
    gc.freeze()


def _stop(exc: BaseException, app: str):
    why = interrupts.reason(exc) if interrupts.is_interrupt(exc) else interrupts.reason(KeyboardInterrupt())
    ended = _end_open_runs("KILLED", why)
    extra = f"; {len(ended)} open MLflow run(s) ended KILLED" if ended else ""
    code = interrupts.exit_code(exc) if interrupts.is_interrupt(exc) else interrupts.exit_code(KeyboardInterrupt())
    sys.stderr.write(f"{app}: interrupted by {why}, stopped (exit {code}){extra}\n")
    raise SystemExit(code) from None
