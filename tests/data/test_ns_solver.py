"""The pseudo-spectral Navier–Stokes solver (romexp.data.ns): exact solutions and invariants."""

from __future__ import annotations

import numpy as np
import pytest

from romexp.data import ns
from romexp.data.grid import Grid


def random_state(grid: ns.SpectralGrid, seed: int = 0, amplitude: float = 1.0, kmax: int | None = None):
    """A random dealiased, divergence-free spectral state (optionally only modes |k_i| <= kmax)."""
    rng = np.random.default_rng(seed)
    uh = ns.prepare(grid, rng.standard_normal((3, *grid.shape)))
    if kmax is not None:
        keep = (np.abs(grid.kx) <= kmax) & (np.abs(grid.ky) <= kmax) & (np.abs(grid.kz) <= kmax)
        uh = uh * keep
    u = grid.ifft(uh)
    return uh * amplitude / np.sqrt(np.mean(u**2))


def nondim_grid(grid: ns.SpectralGrid) -> Grid:
    z, y, x = grid.coords()
    return Grid(x=x, y=y, z=z, periodic=frozenset("xyz"))


def test_grid_validation_and_dealiasing_mask():
    with pytest.raises(ValueError, match="nx=7"):
        ns.make_grid(7, 8, 8)
    with pytest.raises(ValueError, match="nz=2"):
        ns.make_grid(8, 8, 2)
    g = ns.make_grid(12, 16, 8)
    assert g.shape == (8, 16, 12) and g.spectral_shape == (8, 16, 7)
    assert g.k_max == (2.0, 5.0, 3.0)
    kept = g.dealias.astype(bool)
    assert np.abs(g.kz[:, 0, 0][kept.any(axis=(1, 2))]).max() == 2
    assert np.abs(g.kx[0, 0, :][kept.any(axis=(0, 1))]).max() == 3
    with pytest.raises(ValueError, match="forcing k=3"):
        ns.helical_forcing(3, 1.0, g)  # 3 >= nz/3: would be removed by dealiasing
    with pytest.raises(ValueError, match="positive integer"):
        ns.helical_forcing(1.5, 1.0, g)


def test_projection_is_idempotent_and_solenoidal():
    g = ns.make_grid(16, 12, 8)
    rng = np.random.default_rng(1)
    raw = g.fft(rng.standard_normal((3, *g.shape))) * g.dealias
    assert np.abs(ns.divergence(g, raw)).max() > 1.0  # a random field is not solenoidal
    p = ns.project(g, raw)
    assert np.abs(ns.divergence(g, p)).max() < 1e-13
    np.testing.assert_allclose(ns.project(g, p), p, atol=1e-12)
    # the removed part is a gradient: curl(raw - P raw) = 0
    assert np.abs(ns.curl(g, raw - p)).max() < 1e-11 * np.abs(raw).max()


def test_kinetic_energy_is_parseval():
    g = ns.make_grid(16, 12, 8)
    uh = random_state(g, amplitude=0.7)
    u = g.ifft(uh)
    assert ns.kinetic_energy(g, uh) == pytest.approx(0.5 * np.mean(np.sum(u**2, axis=0)), rel=1e-12)


def test_divergence_stays_at_roundoff_over_many_steps():
    g = ns.make_grid(12, 8, 8)
    nu = 0.02
    fh = g.fft(ns.helical_forcing(1, 0.5, g))
    uh = random_state(g, amplitude=1.0)
    for _ in range(300):
        uh = ns.rk4_step(uh, ns.cfl_dt(uh, g, nu), g, nu, fh)
    u = g.ifft(uh)
    assert np.sqrt(np.mean(u**2)) > 0.1  # still a live flow
    assert np.abs(ns.divergence(g, uh)).max() < 1e-12 * max(1.0, np.abs(u).max())
    assert np.all(uh * (1 - g.dealias) == 0)  # stays dealiased


@pytest.mark.parametrize("plane", ["xy", "xz", "zy"])
def test_taylor_green_2d_decays_at_exp_minus_2_nu_t(plane):
    g = ns.make_grid(16, 12, 8)  # anisotropic grid: every axis pairing
    nu, A = 0.1, 1.3
    u0 = ns.taylor_green(g, amplitude=A, kind="2d", plane=plane)
    uh = ns.prepare(g, u0)
    np.testing.assert_allclose(g.ifft(uh), u0, atol=1e-13)  # exactly resolved, solenoidal
    # its nonlinear term is a pure gradient: the RHS is exactly -2 nu u
    np.testing.assert_allclose(ns.ns_rhs(uh, g, nu), -2 * nu * uh, atol=1e-12)
    t_end = 2.0
    uh, n = ns.integrate(uh, t_end, g, nu, cfl=0.5)
    assert n > 10
    u = g.ifft(uh)
    # the analytic decay, to RK4's truncation error (measured ~3e-10 relative) ...
    np.testing.assert_allclose(u, u0 * np.exp(-2 * nu * t_end), rtol=0, atol=1e-9 * A)
    # ... and exactly RK4's amplification factor R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, z = -2 nu dt
    z = -2 * nu * t_end / n
    R = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    np.testing.assert_allclose(u, u0 * R**n, rtol=0, atol=1e-13 * A)


def test_taylor_green_3d_initial_energy_decay_rate_is_6_nu():
    # not an exact solution, but at t = 0 dE/dt = -nu <|omega|^2> = -2 nu |k|^2 E = -6 nu E
    # (|k|^2 = 3: the amplitude decays at 3 nu)
    g = ns.make_grid(8, 8, 8)
    nu = 0.05
    uh = ns.prepare(g, ns.taylor_green(g, kind="3d"))
    rhs = ns.ns_rhs(uh, g, nu)
    u, du = g.ifft(uh), g.ifft(rhs)
    dEdt = np.mean(np.sum(u * du, axis=0))
    assert dEdt == pytest.approx(-6 * nu * ns.kinetic_energy(g, uh), rel=1e-12)
    assert np.abs(rhs + 3 * nu * uh).max() > 1e-3  # the nonlinear term is active


def test_nonlinear_term_conserves_energy_and_matches_advection():
    g = ns.make_grid(16, 16, 16)
    # low modes only: products are exactly representable and none are dealiased away
    uh = random_state(g, seed=3, kmax=2)
    u = g.ifft(uh)
    n = g.ifft(ns.ns_rhs(uh, g, viscosity=0.0))
    # (a) energy conservation of the inviscid, unforced nonlinear term
    assert abs(np.mean(np.sum(u * n, axis=0))) < 1e-14 * np.mean(np.sum(n**2, axis=0)) ** 0.5
    # (b) n = P[-(u.grad)u]: solenoidal, and it differs from -(u.grad)u by a gradient
    grid = nondim_grid(g)
    adv = np.stack(
        [-(u[0] * grid.diff(u[i], "x") + u[1] * grid.diff(u[i], "y") + u[2] * grid.diff(u[i], "z")) for i in range(3)]
    )
    r = g.fft(n - adv)
    assert np.abs(ns.divergence(g, n, spectral=False)).max() < 1e-12
    assert np.abs(g.ifft(ns.curl(g, r))).max() < 1e-11 * np.abs(adv).max()
    assert np.abs(n - adv).max() > 1e-3 * np.abs(adv).max()  # pressure gradient is nonzero


def test_helical_laminar_flow_is_a_steady_state():
    g = ns.make_grid(8, 8, 12)
    k, F, nu = 2, 0.3, 0.07
    lam = ns.helical_laminar(k, F, nu, g)
    np.testing.assert_allclose(lam[0], F / (nu * k * k) * np.sin(k * g.mesh()[0]) * np.ones(g.shape))
    uh = ns.prepare(g, lam)
    fh = g.fft(ns.helical_forcing(k, F, g))
    scale = np.abs(fh).max()
    assert np.abs(ns.ns_rhs(uh, g, nu, fh)).max() < 1e-13 * scale
    assert np.abs(ns.ns_rhs(uh, g, 2 * nu, fh)).max() > 0.1 * scale  # only the right amplitude
    after = ns.rk4_step(uh, 0.2, g, nu, fh)
    np.testing.assert_allclose(g.ifft(after), lam, atol=1e-12)


def test_cfl_dt_limits():
    g = ns.make_grid(16, 16, 8)
    uh = random_state(g, amplitude=1.0)
    dt1 = ns.cfl_dt(uh, g, viscosity=1e-6, cfl=0.5)
    assert ns.cfl_dt(2 * uh, g, viscosity=1e-6, cfl=0.5) == pytest.approx(dt1 / 2)
    assert ns.cfl_dt(uh, g, viscosity=1e-6, cfl=0.25) == pytest.approx(dt1 / 2)
    u = g.ifft(uh)
    rate = sum(np.abs(u[i]).max() / d for i, d in zip((2, 1, 0), g.spacing))
    assert dt1 == pytest.approx(0.5 / rate)
    # viscous limit: nu |k|max^2 dt <= 2
    kmax2 = sum(k * k for k in g.k_max)
    assert ns.cfl_dt(uh, g, viscosity=10.0) == pytest.approx(2.0 / (10.0 * kmax2))
    assert ns.cfl_dt(uh, g, viscosity=1e-6, dt_max=1e-3) == 1e-3
