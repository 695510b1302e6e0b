"""What a navigator checks of its settings before it flies: its dt against the planner, ``fit_on``.

Used by ``romexp.agent.navigator.Navigator`` and by ``romexp.agent.config`` (before the data are
built), so that both give the same one-line ``NavigatorError``.
"""

from __future__ import annotations

from romexp.conventions import MINUTE
from romexp.errors import NavigatorError, ScenarioError
from romexp.interfaces import planner_steps

FIT_ON = ("train", "all")


def check_steps(planner, dt_s: float, dt_key: str = "dt_s") -> int:
    """N = the planner's horizon in steps of dt_s; also that its ``stage_min`` (planner=dp_forward's
    stage) is a whole number of steps. What a navigator needs of dt (a closed loop's duration is not)."""
    shown = f"{dt_key}={dt_s / MINUTE if dt_key.endswith('_min') else dt_s:g}"
    try:
        n = planner_steps(planner, dt_s, dt_key=dt_key)  # the planner owns its step count
    except ScenarioError as exc:
        raise NavigatorError(f"{shown}: {exc}") from None
    stage = getattr(planner, "stage_min", None)
    if stage is not None:
        k = float(stage) * MINUTE / dt_s
        if k < 1.0 - 1e-9 or abs(k - round(k)) > 1e-6:
            raise NavigatorError(
                f"planner.stage_min={float(stage):g}: must be a whole number of steps of {shown} "
                f"({dt_s / MINUTE:g} min); set it to a multiple of {dt_s / MINUTE:g} min or choose a dt that divides it"
            )
    return n


def check_fit_on(fit_on) -> str:
    """``fit_on`` is "train" or "all" (``Navigator``'s docstring)."""
    if fit_on not in FIT_ON:
        raise NavigatorError(
            f"fit_on={fit_on!r}: must be 'train' (the data group's training episodes) or 'all' "
            "(every episode of the set, nothing held out)"
        )
    return fit_on
