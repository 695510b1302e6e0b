"""The two-layer test wind of the baseline and DP planner tests (a layer switching from westward
to eastward at 22.5 km), its planning context and a rate table."""

from __future__ import annotations

import numpy as np

from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext
from romexp.rom.basis import ModalBasis
from romexp.sim.actuator import RateTable

DT, N = 600.0, 8


Z_MIN, Z_MAX, U_MAX = 16e3, 29e3, 1.0


def basis_two_layer() -> ModalBasis:
    g = Grid(x=np.linspace(-5e5, 5e5, 9), y=np.linspace(-5e5, 5e5, 9), z=np.linspace(15e3, 30e3, 9))
    Z, _Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    layer = 10.0 * np.tanh((Z - 22.5e3) / 2e3)
    zero = np.zeros_like(Z)
    mean = np.stack([layer, 0.3 * np.sin(X / 3e5)])
    modes = np.stack([np.stack([layer, zero])])  # the mode can flip the layers
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(1))


def ctx(basis, target_x=2e5, actuator=None, z_min=Z_MIN, z_max=Z_MAX, n=N, radius=5e4):
    u_max = actuator.u_max if actuator is not None else U_MAX
    return PlanningContext(
        basis=basis,
        dt=DT,
        n_steps=n,
        target=np.array([target_x, 0.0]),
        z_min=z_min,
        z_max=z_max,
        u_max=u_max,
        radius=radius,
        actuator=actuator,
    )


def C(a=0.0, n=N):
    return np.full((n + 1, 1), a)


def rate_table(tmp_path, discrete=False):
    p = tmp_path / "rates.csv"
    p.write_text("altitude_km,climb_mps,sink_mps\n15,0.2,0.6\n30,0.5,0.1\n")
    return RateTable(str(p), discrete=discrete)
