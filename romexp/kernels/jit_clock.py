"""How long numba spends compiling (or loading from its cache) the kernels: a process-wide clock.

The first call of a kernel in a process compiles it (a fresh install: seconds; ~8.8 s inside
the first plan of a fresh clone's ``make run``) or loads it from numba's on-disk cache. That
one-off cost is not the planner's per-step time, so the closed loop (``romexp.sim.loop``)
takes the compile time spent inside a plan out of that step's ``solve_time`` and reports it as
the run's ``jit_compile_s``: the RT metrics (``solve_p50/p95/max_ms``) of a first run are then
those of a second run, within noise, and the compile time is still in the record.

``seconds()`` is the total wall time of numba's top-level ``numba:compile`` events in this
process (nested compiles of a kernel's callees are counted once, inside their caller's).
"""

from __future__ import annotations

import threading
import time

_lock = threading.Lock()
_state = {"depth": 0, "start": 0.0, "seconds": 0.0, "count": 0}
_installed = [False]


def _install() -> None:
    if _installed[0]:
        return
    try:
        from numba.core import event
    except Exception:  # numba without the event API: no clock (seconds() stays 0)
        _installed[0] = True
        return

    class _Clock(event.Listener):
        def on_start(self, ev) -> None:
            with _lock:
                if _state["depth"] == 0:
                    _state["start"] = time.perf_counter()
                _state["depth"] += 1

        def on_end(self, ev) -> None:
            with _lock:
                _state["depth"] = max(_state["depth"] - 1, 0)
                if _state["depth"] == 0:
                    _state["seconds"] += time.perf_counter() - _state["start"]
                    _state["count"] += 1

    event.register("numba:compile", _Clock())
    _installed[0] = True


def seconds() -> float:
    """Seconds numba has spent compiling / loading kernels in this process so far."""
    _install()
    with _lock:
        extra = time.perf_counter() - _state["start"] if _state["depth"] else 0.0
        return float(_state["seconds"] + extra)


def count() -> int:
    """Top-level compilations (or cache loads) so far."""
    _install()
    return int(_state["count"])
