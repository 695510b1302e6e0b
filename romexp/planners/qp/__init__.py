"""QP solvers of the condensed MPC problem, pluggable components (role ``QPSolver``).

Every SQP iteration of ``romexp.planners`` solves, in the step d of the normalised inputs,

    min 1/2 d'Hd + g'd   s.t.   lbx <= d <= ubx,   lba <= c cumsum(d) <= uba        (H n x n, SPD)

(box on the inputs, the altitude bounds as cumulative-sum rows; c = dt u_max / (z_max - z_min)).
A solver is selected in the planner yaml by a nested ``_target_``:

    qp: {_target_: romexp.planners.qp.ipm.CumsumIPM, tol: 1.0e-8, max_iter: 50}
    qp: {_target_: romexp.planners.qp.conic.ConicQP, plugin: daqp}

or by a shorthand string (``SHORTHANDS``: "ipm", "qpoases", "daqp", "osqp", "proxqp"). A new
solver is a class with ``setup(n, c)`` and ``solve(...)`` (below) and a yaml, no planner edit.
The planner copies the configured component (``copy.copy``) once per start and calls
``setup`` on each copy, so hot-starting solvers keep one working set per start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass
class QPResult:
    x: np.ndarray  # (n,) the step (meaningful only when ok)
    ok: bool  # converged
    iterations: int
    status: str  # "converged" or the solver's reason


@runtime_checkable
class QPSolver(Protocol):
    """Role of a condensed-QP solver: configured by its constructor, sized by ``setup``."""

    def setup(self, n: int, c: float) -> None:
        """Size the solver for n inputs and the cumulative-sum factor c (> 0); fitted state in ``*_``."""

    def solve(
        self, H: np.ndarray, g: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, lba: np.ndarray, uba: np.ndarray
    ) -> QPResult:
        """Solve the QP above; never raises on bad data (returns ``ok=False``)."""


SHORTHANDS = ("ipm", "qpoases", "daqp", "osqp", "proxqp")
"""Strings accepted for a planner's ``qp``: "ipm" = ``CumsumIPM()``, the others ``ConicQP(plugin)``."""


def resolve_qp(value: Any, key: str = "qp") -> QPSolver:
    """A ``QPSolver`` from a component, a shorthand string or a ``{_target_: ...}`` mapping;
    anything else fails naming ``key`` and the valid choices."""
    if isinstance(value, str):
        if value == "ipm":
            from romexp.planners.qp.ipm import CumsumIPM

            return CumsumIPM()
        if value in SHORTHANDS:
            from romexp.planners.qp.conic import ConicQP

            return ConicQP(plugin=value)
        raise ValueError(
            f"{key}={value!r}: not a QP solver; use one of {', '.join(SHORTHANDS)} or a component "
            "{_target_: romexp.planners.qp.ipm.CumsumIPM | romexp.planners.qp.conic.ConicQP, ...}"
        )
    if isinstance(value, dict) or (hasattr(value, "_target_") and hasattr(value, "keys")):
        from hydra.utils import instantiate

        if "_target_" not in value:
            raise ValueError(f"{key}: a QP solver mapping needs a _target_ (e.g. romexp.planners.qp.ipm.CumsumIPM)")
        value = instantiate(value, _convert_="all")
    if not isinstance(value, QPSolver):
        raise ValueError(
            f"{key}={value!r}: not a QP solver (needs setup(n, c) and solve(H, g, lbx, ubx, lba, uba)); "
            f"use one of {', '.join(SHORTHANDS)} or a {{_target_: ...}} component"
        )
    return value


__all__ = ["SHORTHANDS", "QPResult", "QPSolver", "resolve_qp"]
