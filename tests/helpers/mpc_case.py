"""The MPC planners' test case: two wind layers (one eastward, one westward), its planning context and coefficients."""

from __future__ import annotations

import numpy as np

from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext
from romexp.planners import SQPPlanner
from romexp.rom.basis import ModalBasis

DT = 600.0


N = 12


Z_MID, Z_SCALE, SPEED = 22.5e3, 2.0e3, 10.0


Z_MIN, Z_MAX, U_MAX = 16e3, 29e3, 1.0


def layer_u(z):
    """Eastward above Z_MID, westward below, smoothly switched."""
    return SPEED * np.tanh((np.asarray(z) - Z_MID) / Z_SCALE)


def two_layer_basis(in_mode: bool = False) -> ModalBasis:
    g = Grid(x=np.linspace(-5e5, 5e5, 9), y=np.linspace(-5e5, 5e5, 9), z=np.linspace(15e3, 30e3, 9))
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    zero = np.zeros_like(Z)
    layer = layer_u(Z)
    small = 0.5 * np.sin(X / 3e5) * np.cos(Y / 4e5)  # something non-trivial in v
    if in_mode:
        mean = np.stack([zero, small])
        modes = np.stack([np.stack([layer, zero]), np.stack([zero, np.cos(Z / 5e3)])])
    else:
        mean = np.stack([layer, small])
        modes = np.stack([np.stack([zero + 0.2 * np.cos(Y / 3e5), zero]), np.stack([zero, np.cos(Z / 5e3)])])
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(2))


def context(basis, target_x=2e5, n=N):
    return PlanningContext(
        basis=basis,
        dt=DT,
        n_steps=n,
        target=np.array([target_x, 0.0]),
        z_min=Z_MIN,
        z_max=Z_MAX,
        u_max=U_MAX,
        radius=5e4,
    )


def make(cls=SQPPlanner, basis=None, target_x=2e5, n=N, **kw):
    p = cls(horizon_h=n * DT / 3600.0, **kw)
    p.setup(context(basis if basis is not None else two_layer_basis(), target_x, n))
    return p


def coeffs(a0=0.0, a1=0.0, n=N):
    return np.tile([a0, a1], (n + 1, 1)).astype(float)
