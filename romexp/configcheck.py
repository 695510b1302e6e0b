"""Typed configs for every group, read from the component's own constructor.

Each group's yaml names a class (``_target_``); its constructor's parameters and their type
annotations are the schema. ``check_node`` rejects, before anything is built, a key the
class does not take (listing the valid ones) and a value whose type does not fit the
annotation (``float`` takes ints, ``int`` no floats, ``bool`` only booleans, ``X | None``
also null, ``tuple``/``list``/``Sequence[X]`` sequences whose items must fit ``X``; a nested
mapping with its own ``_target_`` is checked against its class in turn). A user's component
gets the same checks for free.
Range checks (``horizon_h > 0``, ...) stay in the constructors, which name key and value.
A key that was renamed (``RENAMED_KEYS``) is rejected with its new name for that class.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import inspect
import types
import typing
from typing import Any

from hydra.utils import get_class
from omegaconf import DictConfig, ListConfig, OmegaConf

from romexp.errors import ConfigTypeError

# keys that were renamed: old -> the new names (the one the class takes is the rename). n_levels
# meant four things: the SQP/RTI's level start profiles, the DPs' commands of a continuous
# actuator per step/stage, the greedy planner's candidate altitudes (0.2.0 -> next release)
RENAMED_KEYS: dict[str, tuple[str, ...]] = {"n_levels": ("n_level_starts", "n_commands", "n_candidates")}


def renamed_key(key: str, valid) -> str | None:
    """The new name of ``key`` among the keys ``valid`` of one component, when it was renamed."""
    return next((new for new in RENAMED_KEYS.get(key, ()) if new in valid), None)


_NAMES = {
    float: "a number",
    int: "an integer",
    bool: "true or false",
    str: "a string",
    tuple: "a list",
    list: "a list",
    dict: "a mapping",
}


# what typing.get_origin returns for list[X], tuple[X, ...], Sequence[X] (collections.abc's,
# never typing.Sequence itself), and the bare classes
_SEQUENCES = (tuple, list, collections.abc.Sequence, typing.Sequence)


def _fits(value: Any, hint: Any) -> bool | None:
    """True/False when the hint is understood, None when it is not (then no check)."""
    if hint is Any or hint is inspect.Parameter.empty:
        return None
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        results = [_fits(value, h) for h in typing.get_args(hint)]
        if any(r is True for r in results):
            return True
        return None if any(r is None for r in results) else False
    if hint is type(None):
        return value is None
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is bool:
        return isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin in _SEQUENCES or hint in _SEQUENCES:
        if not isinstance(value, (list, tuple, ListConfig)):
            return False
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        if len(args) != 1:  # bare, or a fixed-length tuple[X, Y]: no per-item check
            return True
        items = [_fits(v, args[0]) for v in value]
        return not any(r is False for r in items)
    if origin is dict or hint is dict:
        return isinstance(value, (dict, DictConfig))
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):  # a settings object: given as a mapping
        return isinstance(value, (dict, DictConfig))
    return None


def _describe(hint: Any) -> str:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return " or ".join("null" if h is type(None) else _describe(h) for h in typing.get_args(hint))
    if origin in _SEQUENCES or hint in _SEQUENCES:
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        return f"a list of {_describe(args[0]).removeprefix('a ').removeprefix('an ')}s" if len(args) == 1 else "a list"
    return _NAMES.get(origin or hint, getattr(hint, "__name__", str(hint)))


def check_node(group: str, node: DictConfig) -> None:
    """Check the keys and value types of one group's config against its ``_target_`` class."""
    target = node.get("_target_")
    if target is None:
        return
    try:
        cls = get_class(str(target))
    except Exception as exc:
        raise ConfigTypeError(f"{group}._target_={target!r}: cannot be imported ({exc})") from exc
    sig = inspect.signature(cls.__init__ if inspect.isclass(cls) else cls)
    try:
        hints = typing.get_type_hints(cls.__init__ if inspect.isclass(cls) else cls)
    except Exception:
        hints = {}
    params = {k: p for k, p in sig.parameters.items() if k != "self" and p.kind not in (p.VAR_POSITIONAL,)}
    takes_kwargs = any(p.kind == p.VAR_KEYWORD for p in params.values())
    valid = [k for k, p in params.items() if p.kind != p.VAR_KEYWORD]
    values = OmegaConf.to_container(node, resolve=True)
    assert isinstance(values, dict)  # node is a DictConfig (a group option)
    for k, value in values.items():
        key = str(k)
        if key.startswith("_") and key.endswith("_"):
            continue
        if key not in params:
            if takes_kwargs:
                continue
            new = renamed_key(key, valid)
            if new is not None:
                raise ConfigTypeError(
                    f"{group}.{key}: renamed {group}.{new} in {cls.__name__}; write {new}: {value!r} instead"
                )
            raise ConfigTypeError(f"{group}.{key}: not a parameter of {cls.__name__}; valid keys: {', '.join(valid)}")
        if isinstance(value, dict) and "_target_" in value:  # a nested component (a QP solver ...)
            check_node(f"{group}.{key}", node[key])
            continue
        hint = hints.get(key, params[key].annotation)
        if _fits(value, hint) is False:
            raise ConfigTypeError(f"{group}.{key}={value!r}: expected {_describe(hint)} (got {type(value).__name__})")
