"""Compiled numerical kernels (numba), written by hand as plain loops.

Why hand-written: the closed loop calls a few small, sequential computations hundreds of
times per run (the RK4 forecast of the ROM over a horizon; the spline wind with its Jacobian
and Hessian at the stages of a horizon). At these sizes (r ~ 10 modes, N ~ 72 stages) NumPy's
per-call overhead, not arithmetic, is the cost: a NumPy RK4 step is ~30 array calls, the
vectorised spline ~60. As numba loops they run in microseconds. Each algorithm exists once,
here; the tests compare every kernel with an independent NumPy reference (tests/kernels/).

- ``rk4``: ``quad_forecast``, ``quad_step_jacobian``, ``guard`` (``romexp.rom.quadratic``);
- ``bspline``: ``bspline_wind`` (``romexp.planners.wind``);
- ``field``: ``field_point`` (``romexp.planners.pressure_dp``, ``romexp.sim.pressure_balloon``);
- beside the code they serve, with the same decorator (``romexp.kernels._jit.njit``): the
  interior-point QP (``romexp.planners.qp.ipm_kernel``) and the DP value iteration
  (``romexp.planners.dp``).

Compilation: on the first call in a fresh environment (a few seconds in all), then cached
on disk (``romexp/kernels/__pycache__`` or ``$NUMBA_CACHE_DIR``). ``ROMEXP_NUMBA=0`` or
``NUMBA_DISABLE_JIT=1`` run the same source as Python (slow; for debugging). ``info()`` tells
which path runs, for run records.
"""

from __future__ import annotations

import json

import numba

from romexp.kernels._jit import jit_disabled_reason

_REASON = jit_disabled_reason()  # decided once, when the kernels were decorated


def info() -> dict[str, str]:
    """Which path the kernels take: {"kernels": "numba" | "python", "numba": version[, "reason"]}."""
    out = {"kernels": "python" if _REASON else "numba", "numba": str(numba.__version__)}
    if _REASON:
        out["reason"] = f"{_REASON}: numba's JIT is off, the kernels' source runs as Python"
    return out


def kernel_tag() -> str:
    """The kernel path as one string: ``info()`` as JSON, e.g. ``{"kernels": "numba", "numba": "0.68.1"}``
    (or ``"python"`` with the reason): a run's tag and part of a fit-cache key."""
    return json.dumps(info(), sort_keys=True, default=str)


__all__ = ["info", "kernel_tag"]
