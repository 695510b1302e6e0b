"""The JIT clock (romexp.kernels.jit_clock): numba's first-call compile time is measured once per
kernel and taken out of the step's planning time, so a first run's RT equals a second run's."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numba
import numpy as np
import pytest

from romexp.interfaces import PlanResult
from romexp.kernels import jit_clock
from romexp.kernels._jit import jit_disabled_reason
from romexp.sim.loop import decide

pytestmark = pytest.mark.skipif(bool(jit_disabled_reason()), reason="numba's JIT is off")


def _fresh_kernels():
    """An outer kernel calling an inner one, never compiled before (no cache)."""
    salt = float(time.perf_counter_ns() % 1000)

    @numba.njit(cache=False)
    def inner(x):
        return x * 2.0 + salt

    @numba.njit(cache=False)
    def outer(a):
        s = 0.0
        for v in a:
            s += inner(v)
        return s

    return outer


def test_a_first_call_is_clocked_once_and_a_second_not_at_all():
    outer = _fresh_kernels()
    s0, c0 = jit_clock.seconds(), jit_clock.count()
    outer(np.arange(3.0))
    s1, c1 = jit_clock.seconds(), jit_clock.count()
    assert c1 - c0 == 1 and s1 - s0 > 0.01  # outer with its callee: one top-level compile
    outer(np.arange(5.0))
    assert jit_clock.count() == c1 and jit_clock.seconds() == pytest.approx(s1)


class _Planner:
    """Calls a kernel compiled on its first plan; reports its own wall time as the solve time."""

    def __init__(self):
        self.kernel = _fresh_kernels()

    def plan(self, x0, t, coeffs):
        t0 = time.perf_counter()
        self.kernel(np.arange(4.0))
        time.sleep(0.02)  # the planning work proper
        return PlanResult(u=np.zeros(3), x=np.zeros((4, 3)), solve_time_s=time.perf_counter() - t0)


def test_decide_takes_the_compile_out_of_the_solve_time():
    model = SimpleNamespace(basis_=SimpleNamespace(n_modes=0), forecast=lambda a, dt, n: np.zeros((n + 1, 0)))
    actuator = SimpleNamespace(apply=lambda u, z: u)
    obs = SimpleNamespace()
    planner = _Planner()
    times = []
    for k in range(3):
        j0 = jit_clock.seconds()
        dec = decide(model, None, planner, actuator, None, obs, np.zeros(3), 600.0 * k, 600.0, 3, None)
        times.append((dec.solve_time, jit_clock.seconds() - j0))
    (first, jit_first), (second, jit_second), _ = times
    assert jit_first > 0.01 and jit_second == 0.0
    assert 0.015 < first < 0.02 + 0.5 * jit_first + 0.05  # the sleep, not the compile
    assert abs(first - second) < max(0.05, 0.5 * jit_first)
