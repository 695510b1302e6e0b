"""The record of one closed loop (``romexp.sim.loop.run_closed_loop``): per-step arrays and totals.

A plain data type: ``romexp.metrics`` reduces it to numbers, ``romexp.sim.trajectory`` writes it
as the CF trajectory of ``trajectory.nc`` (``trajectory_dataset(result)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ClosedLoopResult:
    """Per-step records of one closed loop; arrays over steps k = 0..K (positions) or 0..K-1."""

    t: np.ndarray  # (K + 1,) s
    x: np.ndarray  # (K + 1, 3) m
    u: np.ndarray  # (K,) m/s applied
    v_true: np.ndarray  # (K, 3) true wind at the agent at t_k
    v_pred: np.ndarray  # (K, 3) estimated wind at the agent at t_k
    field_rmse: np.ndarray  # (K,) m/s, estimated vs true horizontal wind field
    solve_time: np.ndarray  # (K,) s
    success: np.ndarray  # (K,) bool
    in_domain: np.ndarray  # (K + 1,) bool
    a_hat: np.ndarray  # (K, r)
    a_true: np.ndarray  # (K, r)
    target: np.ndarray  # (2,) m
    radius: float  # m
    u_max: float
    wall_time_s: float = 0.0
    rom_blowups: int = 0
    plans: list = field(default_factory=list)
    vertical_advection: bool = False  # the true w moved the agent (scenario.advect_vertical)
    cost_weights: dict = field(default_factory=dict)  # the planner's w_p, w_u, length_scale_km (J_cl)
    out_of_domain: dict = field(default_factory=dict)  # fractions of time past each face (romexp.sim.domain)
    frame: dict = field(default_factory=dict)  # t0, lat0, lon0 of the data (romexp.sim.trajectory.frame_of)
    jit_compile_s: float = 0.0  # numba compiling / loading kernels during the loop (romexp.kernels.jit_clock)
