"""Lets BLE 1.0.1 (Feb 2022) run on Python 3.11 with a current scikit-learn, without editing BLE.

Loaded in BLE's virtualenv from a ``.pth`` file that ``make ble`` writes (before BLE is imported):

1. Python 3.11's dataclasses refuse a field default whose class is unhashable ("mutable
   default ... is not allowed"; google/balloon-learning-environment#22). BLE has such defaults
   (``units.Power``/``Distance``/``Energy`` in ``BalloonState``, ``vae.FieldShape``). For classes
   of BLE only, the check sees them as hashable and the class is restored right after: Python
   3.10's behaviour (one shared default instance). Nothing else changes.
2. scikit-learn >= 1.1 returns a multi-target GP's predictive std as (n, n_targets) instead of
   (n,). BLE's ``WindGP`` fits u and v as two targets with one kernel (``normalize_y=False``), so
   the columns are equal; ``WindGP.query_batch`` is given back column 0 (checked equal).
"""

from __future__ import annotations

import dataclasses
import importlib.abc
import sys
from typing import Any

_BLE = "balloon_learning_environment"


def _patch_dataclasses() -> None:
    dc: Any = dataclasses  # private names of the module (mypy knows only its public ones)
    if sys.version_info < (3, 11) or getattr(dc, "_romexp_ble_shim", False):
        return
    get_field = dc._get_field

    def _get_field(cls, name, type_, *args, **kwargs):
        default = cls.__dict__.get(name, dataclasses.MISSING)
        kind = type(default)
        if (
            default is not dataclasses.MISSING
            and not isinstance(default, dataclasses.Field)
            and getattr(kind, "__hash__", 0) is None
            and str(getattr(kind, "__module__", "")).startswith(_BLE)
        ):
            own = "__hash__" in kind.__dict__
            saved = kind.__dict__.get("__hash__")
            setattr(kind, "__hash__", object.__hash__)  # noqa: B010  (mypy: __hash__ assigned on a class)
            try:
                return get_field(cls, name, type_, *args, **kwargs)
            finally:
                if own:
                    setattr(kind, "__hash__", saved)  # noqa: B010
                else:
                    del kind.__hash__
        return get_field(cls, name, type_, *args, **kwargs)

    dc._get_field = _get_field
    dc._romexp_ble_shim = True


def _patch_wind_gp(module) -> None:
    import numpy as np

    query = module.WindGP.query_batch

    def query_batch(self, locations):
        means, std = query(self, locations)
        std = np.asarray(std)
        if std.ndim == 2:
            if not np.allclose(std, std[:, :1]):
                raise RuntimeError("romexp BLE shim: WindGP std columns differ (scikit-learn changed again)")
            std = std[:, 0]
        return means, std

    module.WindGP.query_batch = query_batch


class _AfterImport(importlib.abc.MetaPathFinder):
    """Runs a hook right after a named module has executed."""

    def __init__(self, hooks):
        self.hooks = hooks

    def find_spec(self, fullname, path, target=None):
        hook = self.hooks.get(fullname)
        if hook is None:
            return None
        for finder in sys.meta_path:
            if type(finder).__name__ == "_AfterImport" or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None:
            return None
        exec_module = loader.exec_module

        def run(module):
            exec_module(module)
            hook(module)

        setattr(loader, "exec_module", run)  # noqa: B010  (mypy: a method is assigned on this one loader)
        return spec


def install() -> None:
    _patch_dataclasses()
    if not any(type(f).__name__ == "_AfterImport" for f in sys.meta_path):  # once, however often it is run
        sys.meta_path.insert(0, _AfterImport({_BLE + ".env.wind_gp": _patch_wind_gp}))


install()
