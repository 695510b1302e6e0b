"""Ctrl-C and SIGTERM: stop a run at once, end its MLflow run KILLED, never keep it as a result.

``install()`` (called by the ``romexp`` commands, main thread only) replaces the SIGINT and
SIGTERM handlers with one that records the signal and raises ``Interrupted`` (a
``KeyboardInterrupt``) wherever Python runs next, so data generation, fitting and tracking stop
as they would on Ctrl-C, and SIGTERM gets the same cleanup instead of killing the process.

Compiled solvers can swallow it: CasADi polls Python's signals during a solve and turns the
raised interrupt into a C++ exception, which reaches Python as a ``RuntimeError`` or as a
failed solve that a planner's ``except Exception`` reports as a solver failure. The closed
loop therefore calls ``check()`` after every plan and at every step: a recorded signal is
raised again there, whatever the solver returned, so an interrupt is never counted as a
solver failure nor finished as a result.

Once the interrupt is on its way, a second signal does not raise again (the cleanup that ends
the runs KILLED is not cut short); a third one exits at once (code 128 + signal number).
"""

from __future__ import annotations

import os
import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state: dict = {"signum": None, "count": 0}


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal; ``exit_code`` is the shell's 128 + signal number (130, 143)."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def _handler(signum: int, frame) -> None:
    _state["count"] += 1
    if _state["signum"] is None:
        _state["signum"] = signum
    if _state["count"] == 1:
        raise Interrupted(signum)
    if _state["count"] >= 3:
        os._exit(128 + signum)
    sys.stderr.write("romexp: stopping (ending the MLflow runs); signal once more to exit at once\n")


def install() -> bool:
    """Install the handlers (main thread only; False elsewhere). Installing them again keeps a
    signal already received; a first install starts from none."""
    if threading.current_thread() is not threading.main_thread():
        return False
    if all(signal.getsignal(s) is _handler for s in SIGNALS):
        return True
    reset()
    for s in SIGNALS:
        signal.signal(s, _handler)
    return True


def reset() -> None:
    _state.update(signum=None, count=0)


def pending() -> int | None:
    """The signal number received since ``install()``/``reset()``, else None."""
    return _state["signum"]


def check(cause: BaseException | None = None) -> None:
    """Raise ``Interrupted`` if a signal arrived (``cause``: what a solver raised instead)."""
    if _state["signum"] is not None:
        raise Interrupted(_state["signum"]) from cause


def is_interrupt(exc: BaseException) -> bool:
    return isinstance(exc, KeyboardInterrupt)


def reason(exc: BaseException) -> str:
    """The end reason recorded on a KILLED run: 'SIGINT', 'SIGTERM' or 'KeyboardInterrupt'."""
    if isinstance(exc, Interrupted):
        return signal.Signals(exc.signum).name
    sig = _state["signum"]
    return signal.Signals(sig).name if sig is not None else type(exc).__name__


def exit_code(exc: BaseException) -> int:
    """130 for SIGINT / a plain KeyboardInterrupt, 143 for SIGTERM."""
    if isinstance(exc, Interrupted):
        return exc.exit_code
    sig = _state["signum"]
    return 128 + (sig if sig is not None else signal.SIGINT)
