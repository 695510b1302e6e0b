"""Leaving the data box: how long the agent spent past each horizontal face of the grid.

Outside the box the true wind is read at the nearest face (``romexp.data.interp`` clamps), so a
run that leaves it flies in an invented wind. With states x_k (k = 0..K, equally spaced in
time) and the box [x_lo, x_hi] x [y_lo, y_hi] (m), the fraction of time past a face is the
fraction of states beyond it, e.g. west = mean_k [x_k < x_lo]; ``outside`` is the fraction
of states past any face (a corner counts once there and for both of its faces).
"""

from __future__ import annotations

import logging

import numpy as np

FACES = ("west", "east", "south", "north")

log = logging.getLogger(__name__)


def domain_exit(x: np.ndarray, box: tuple[float, float, float, float]) -> dict[str, float]:
    """Fractions of the states ``x`` (n, >=2; x east, y north, m) outside the horizontal box
    (x_lo, x_hi, y_lo, y_hi): keys ``outside`` and one per face of ``FACES``."""
    p = np.asarray(x, float)
    if p.ndim != 2 or p.shape[0] == 0 or p.shape[1] < 2:
        raise ValueError(f"states have shape {p.shape}; expected (n >= 1, >= 2) positions (x, y[, z]) in m")
    x_lo, x_hi, y_lo, y_hi = (float(b) for b in box)
    past = {"west": p[:, 0] < x_lo, "east": p[:, 0] > x_hi, "south": p[:, 1] < y_lo, "north": p[:, 1] > y_hi}
    out = {"outside": float(np.mean(np.logical_or.reduce(list(past.values()))))}
    out.update({f: float(np.mean(past[f])) for f in FACES})
    return out


def exit_message(stats: dict[str, float]) -> str | None:
    """One line describing ``domain_exit`` stats, or None if the agent never left the box."""
    if stats["outside"] <= 0.0:
        return None
    faces = ", ".join(f"{f} {100 * stats[f]:.1f} %" for f in FACES if stats[f] > 0)
    return (
        f"the agent was outside the data box {100 * stats['outside']:.1f} % of the time (past the face: {faces}); "
        "there the wind is the box face's, clamped: enlarge the data domain (e.g. data.area) or shorten the run"
    )


def log_domain_exit(x: np.ndarray, grid) -> dict[str, float]:
    """``domain_exit`` of the states in the horizontal box of ``grid`` (x, y axes), logged once
    as a warning when the agent left it; returns the stats."""
    stats = domain_exit(x, (grid.x[0], grid.x[-1], grid.y[0], grid.y[-1]))
    msg = exit_message(stats)
    if msg is not None:
        log.warning("closed loop: %s", msg)
    return stats
