"""Galerkin projection: an analytic periodic case, a direct second computation, and the fitted model."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from romexp.data.grid import Grid
from romexp.rom.basis import ModalBasis
from romexp.rom.galerkin import PODGalerkin, galerkin_operators
from romexp.rom.persistence import Persistence
from romexp.rom.pod import fit_pod
from romexp.rom.quadratic import quadratic_rhs

# ---------------------------------------------------------------------------------------------
# Analytic case. Periodic box Lx x Ly x Lz, fields depending on (x, z) or on y only:
#   sx = sin(a x), cx = cos(a x), sy = sin(b y), cy = cos(b y), sz = sin(c z), cz = cos(c z)
#   modes (u, v, w) with weights (1, 1, cw), each divergence free and of unit mean square:
#     phi1 = sqrt2 (sz, 0, 0)            phi2 = sqrt2 (0, cx, 0)        phi3 = sqrt2 (0, sx, 0)
#     phi4 = beta (0, 0, cx)             phi5 = n5 (cx cz, 0, (a/c) sx sz)
#     phi6 = 2 (0, sx sz, 0)             phi7 = sqrt2 (sy, 0, 0)        phi8 = sqrt2 (cy, 0, 0)
#   with beta = sqrt(2/cw), n5 = 2 / sqrt(1 + cw a^2/c^2);
#   mean ubar = (U0 + S sz, V0, 0); force f = (F sz, Fv cx, Fw sx sz).
# Every product in the projections is a trigonometric polynomial of degree <= 3 per axis, so
# the periodic trapezoid rule with >= 4 points per axis integrates it exactly, and the spectral
# derivatives of these fields are exact: the operators must match the hand-derived values
# below to round-off.
# ---------------------------------------------------------------------------------------------
LX, LY, LZ = 6000.0, 4000.0, 3000.0
A, B, C = 2 * np.pi / LX, 2 * np.pi / LY, 2 * np.pi / LZ
CW = 2.5
U0, V0, S = 7.0, -3.0, 4.0
F, FV, FW = 2e-4, -1e-4, 3e-5
NU = (30.0, 20.0, 0.5)
BETA = np.sqrt(2 / CW)
N5 = 2 / np.sqrt(1 + CW * A**2 / C**2)
R2 = np.sqrt(2.0)


def analytic_case(nx=8, ny=6, nz=6, components=("u", "v", "w")):
    g = Grid(
        x=np.arange(nx) * LX / nx,
        y=np.arange(ny) * LY / ny,
        z=1000.0 + np.arange(nz) * LZ / nz,
        periodic=frozenset({"x", "y", "z"}),
    )
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    sx, cx, sy, cy = np.sin(A * X), np.cos(A * X), np.sin(B * Y), np.cos(B * Y)
    sz, cz = np.sin(C * (Z - 1000.0)), np.cos(C * (Z - 1000.0))
    o = np.zeros_like(X)
    modes = np.array(
        [
            [R2 * sz, o, o],
            [o, R2 * cx, o],
            [o, R2 * sx, o],
            [o, o, BETA * cx],
            [N5 * cx * cz, o, N5 * (A / C) * sx * sz],
            [o, 2 * sx * sz, o],
            [R2 * sy, o, o],
            [R2 * cy, o, o],
        ]
    )
    mean = np.array([U0 + S * sz, V0 + o, o])
    force = np.array([F * sz, FV * cx, FW * sx * sz])
    weights = np.array([1.0, 1.0, CW])
    if components == ("u", "v"):
        keep = [0, 1, 2, 5, 6, 7]  # the modes without w
        modes, mean, force, weights = modes[keep][:, :2], mean[:2], force[:2], weights[:2]
    basis = ModalBasis(
        grid=g, components=components, component_weights=weights, mean=mean, modes=modes, energies=np.ones(len(modes))
    )
    return basis, force


def analytic_operators():
    """Hand-derived b, L, Q (1-based mode numbers in the comments)."""
    r = 8
    b, L, Q = np.zeros(r), np.zeros((r, r)), np.zeros((r, r, r))
    b[0] = (F - NU[2] * C**2 * S) / R2  # <D ubar + f, phi1>
    b[1] = FV / R2
    b[4] = CW * FW * N5 * (A / C) / 4
    # viscous terms: every mode is an eigenfunction of D
    lam = [
        NU[2] * C**2,
        NU[0] * A**2,
        NU[0] * A**2,
        NU[0] * A**2,
        NU[0] * A**2 + NU[2] * C**2,
        NU[0] * A**2 + NU[2] * C**2,
        NU[1] * B**2,
        NU[1] * B**2,
    ]
    L[np.arange(r), np.arange(r)] = -np.array(lam)
    # mean advection -(ubar.grad) phi_j: uniform U0, V0 rotate cos/sin pairs; the shear S sz couples
    L[2, 1], L[1, 2] = U0 * A, -U0 * A  # phi2 <-> phi3
    L[5, 1], L[1, 5] = S * A / R2, -S * A / R2  # phi2 <-> phi6
    L[7, 6], L[6, 7] = -V0 * B, V0 * B  # phi7 <-> phi8
    # phi4, phi5 (w): mean advection of w and -(phi4 . grad) ubar = -beta cx S c cz e_x
    L[4, 3] = CW * S * BETA * N5 * A**2 / (4 * C) - BETA * S * C * N5 / 4
    L[3, 4] = -CW * S * BETA * N5 * A**2 / (4 * C)
    # quadratic terms Q[k, i, j] = <-(phi_i . grad) phi_j, phi_k>
    Q[5, 0, 1], Q[1, 0, 5] = A, -A  # phi1 advecting phi2 <-> phi6
    Q[4, 0, 3] = CW * R2 * BETA * N5 * A**2 / (4 * C)  # phi1 advecting phi4 <-> phi5
    Q[3, 0, 4] = -CW * R2 * BETA * N5 * A**2 / (4 * C)
    Q[4, 3, 0], Q[0, 3, 4] = -R2 * BETA * C * N5 / 4, R2 * BETA * C * N5 / 4  # phi4 advecting phi1 <-> phi5
    return b, L, Q


def test_analytic_periodic_operators():
    basis, force = analytic_case()
    np.testing.assert_allclose(basis.inner(basis.modes, basis.modes), np.eye(8), atol=1e-13)
    b, L, Q = galerkin_operators(basis, NU, force)
    be, Le, Qe = analytic_operators()
    np.testing.assert_allclose(b, be, rtol=0, atol=1e-12 * np.abs(be).max())
    np.testing.assert_allclose(L, Le, rtol=0, atol=1e-10 * np.abs(Le).max())
    np.testing.assert_allclose(Q, Qe, rtol=0, atol=1e-10 * np.abs(Qe).max())
    # scalar viscosity and no force
    b1, _L1, _ = galerkin_operators(basis, 5.0)
    assert abs(b1[0] + 5.0 * C**2 * S / R2) < 1e-12 * 5.0 * C**2 * S and abs(b1[1]) < 1e-15


def test_layerwise_basis_advects_with_zero_w():
    """Without a w component the advecting velocity has w = 0; the (u, v) modes' block is unchanged."""
    basis, force = analytic_case(components=("u", "v"))
    b, L, Q = galerkin_operators(basis, NU, force)
    be, Le, Qe = analytic_operators()
    keep = [0, 1, 2, 5, 6, 7]
    np.testing.assert_allclose(b, be[keep], atol=1e-12 * np.abs(be).max())
    np.testing.assert_allclose(L, Le[np.ix_(keep, keep)], atol=1e-10 * np.abs(Le).max())
    np.testing.assert_allclose(Q, Qe[np.ix_(keep, keep, keep)], atol=1e-10 * np.abs(Qe).max())


def test_quadratic_term_conserves_energy_for_divergence_free_periodic_modes():
    """a . Q(a, a) = <-(v.grad) v, v> = 0 for divergence-free periodic v (any component weights)."""
    basis, _ = analytic_case()
    _, _, Q = galerkin_operators(basis, NU)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.standard_normal(8)
        assert abs(np.einsum("kij,i,j,k->", Q, a, a, a)) < 1e-12 * np.abs(Q).max() * 8


# ---------------------------------------------------------------------------------------------
# Second method: project -(v.grad)v + Dv + f computed directly on the reconstructed field.
# ---------------------------------------------------------------------------------------------
def direct_rhs(basis: ModalBasis, a: np.ndarray, nu, force) -> np.ndarray:
    g = basis.grid
    v = basis.reconstruct(a)
    comps = basis.components
    carrier = {c: (v[comps.index(c)] if c in comps else 0.0) for c in ("u", "v", "w")}
    out = np.empty_like(v)
    for ci in range(len(comps)):
        f = v[ci]
        adv = carrier["u"] * g.diff(f, "x") + carrier["v"] * g.diff(f, "y") + carrier["w"] * g.diff(f, "z")
        lap = nu[0] * g.diff(f, "x", 2) + nu[1] * g.diff(f, "y", 2) + nu[2] * g.diff(f, "z", 2)
        out[ci] = -adv + lap + (force[ci] if force is not None else 0.0)
    return np.array([np.sum(out * basis.quadrature * basis.modes[k]) for k in range(basis.n_modes)])


def smooth_random_fields(g: Grid, m: int, nc: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Z, Y, X = np.meshgrid(
        (g.z - g.z[0]) / np.ptp(g.z), (g.y - g.y[0]) / g.period("y"), (g.x - g.x[0]) / g.period("x"), indexing="ij"
    )
    out = np.zeros((m, nc) + g.shape)
    for _ in range(6):
        kx, ky = rng.integers(0, 3, 2)
        space = np.cos(2 * np.pi * (kx * X + ky * Y) + rng.uniform(0, 6)) * (1 + Z * rng.normal() + Z**2 * rng.normal())
        out += rng.standard_normal((m, nc, 1, 1, 1)) * space
    return 5.0 * out + 3.0


@pytest.mark.parametrize("comps", [("u", "v", "w"), ("u", "v")])
def test_rhs_equals_direct_projection_nonperiodic_z(comps):
    """Periodic x, y (spectral); non-uniform, non-periodic z (finite differences); weights != 1."""
    z = 15e3 + 15e3 * np.linspace(0, 1, 6) ** 1.4
    g = Grid(x=np.arange(8) * 20e3, y=np.arange(6) * 25e3, z=z, periodic=frozenset({"x", "y"}))
    nc = len(comps)
    X = smooth_random_fields(g, 30, nc, seed=2)
    basis = fit_pod(X, g, comps, np.array([1.0, 2.0, 40.0])[:nc], n_modes=7)
    rng = np.random.default_rng(4)
    force = 1e-4 * rng.standard_normal((nc,) + g.shape)
    nu = (40.0, 60.0, 0.3)
    b, L, Q = galerkin_operators(basis, nu, force)
    for _ in range(3):
        a = rng.standard_normal(7) * np.sqrt(basis.energies)
        expect = direct_rhs(basis, a, nu, force)
        got = quadratic_rhs(b, L, Q, a)
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-10 * np.abs(expect).max())
    # b alone is the RHS at the mean
    np.testing.assert_allclose(b, direct_rhs(basis, np.zeros(7), nu, force), atol=1e-12 * np.abs(b).max())


def test_rhs_equals_direct_projection_periodic_3d():
    g = Grid(x=np.arange(8) * 1e3, y=np.arange(8) * 1e3, z=np.arange(6) * 500.0, periodic=frozenset("xyz"))
    X = smooth_random_fields(g, 25, 3, seed=9)
    basis = fit_pod(X, g, ("u", "v", "w"), [1.0, 1.0, 4.0], n_modes=9)
    b, L, Q = galerkin_operators(basis, (10.0, 10.0, 2.5))
    a = np.random.default_rng(1).standard_normal(9) * np.sqrt(basis.energies)
    expect = direct_rhs(basis, a, (10.0, 10.0, 2.5), None)
    np.testing.assert_allclose(quadratic_rhs(b, L, Q, a), expect, atol=1e-10 * np.abs(expect).max())


# ---------------------------------------------------------------------------------------------
# The fitted models on a contract dataset
# ---------------------------------------------------------------------------------------------
def analytic_dataset(with_visc=True) -> xr.Dataset:
    basis, force = analytic_case()
    rng = np.random.default_rng(3)
    a = rng.standard_normal((40, 8)) * np.linspace(3, 0.5, 8)
    fields = basis.reconstruct(a)
    g = basis.grid
    data = {c: (("time", "z", "y", "x"), fields[:, i]) for i, c in enumerate("uvw")}
    data.update({f"force_{c}": (("z", "y", "x"), force[i]) for i, c in enumerate("uvw")})
    attrs = {"periodic": "x y z", "inner_product_weights": [1.0, 1.0, CW]}
    if with_visc:
        attrs.update(viscosity_x=NU[0], viscosity_y=NU[1], viscosity_z=NU[2])
    return xr.Dataset(data, coords={"time": np.arange(40) * 300.0, "z": g.z, "y": g.y, "x": g.x}, attrs=attrs)


def test_pod_galerkin_fit_matches_operators_of_its_basis():
    ds = analytic_dataset()
    model = PODGalerkin(n_modes=6).fit(ds)
    assert model.n_modes == 6 and model.basis_.n_modes == 6
    np.testing.assert_allclose(model.viscosity_, NU)
    b, L, Q = galerkin_operators(model.basis_, NU, model.force_)
    np.testing.assert_allclose(model.b_, b)
    np.testing.assert_allclose(model.L_, L)
    np.testing.assert_allclose(model.Q_, Q)
    assert model.train_coeffs_.shape == (40, 6)
    assert model.bound_ == pytest.approx(3.0 * np.linalg.norm(model.train_coeffs_, axis=1).max())
    # the fitted RHS equals the direct projection at the training states
    a = model.train_coeffs_[5]
    np.testing.assert_allclose(
        model.rhs(a), direct_rhs(model.basis_, a, NU, model.force_), atol=1e-10 * np.abs(model.rhs(a)).max()
    )


def test_pod_galerkin_viscosity_sources():
    ds = analytic_dataset(with_visc=False)
    with pytest.raises(ValueError, match="viscosity_m2ps"):
        PODGalerkin(n_modes=4).fit(ds)
    m1 = PODGalerkin(n_modes=4, viscosity_m2ps=12.0).fit(ds)
    np.testing.assert_allclose(m1.viscosity_, [12.0, 12.0, 12.0])
    m3 = PODGalerkin(n_modes=4, viscosity_m2ps=[1.0, 2.0, 0.1]).fit(analytic_dataset())  # overrides attrs
    np.testing.assert_allclose(m3.viscosity_, [1.0, 2.0, 0.1])
    with pytest.raises(ValueError, match="viscosity_m2ps"):
        PODGalerkin(n_modes=4, viscosity_m2ps=[1.0, 2.0]).fit(ds)
    with pytest.raises(ValueError, match="viscosity_m2ps"):
        PODGalerkin(n_modes=4, viscosity_m2ps=-1.0).fit(ds)
    with pytest.raises(ValueError, match="max_substep_s"):
        PODGalerkin(n_modes=4, max_substep_s=0.0).fit(analytic_dataset())


def test_persistence_freezes_coefficients():
    ds = analytic_dataset()
    model = Persistence(n_modes=5).fit(ds)
    assert model.n_modes == 5
    a0 = model.train_coeffs_[3]
    np.testing.assert_array_equal(model.forecast(a0, 3600.0, 4), np.tile(a0, (5, 1)))
    np.testing.assert_array_equal(model.step_jacobian(a0, 3600.0), np.eye(5))
    assert Persistence(energy=1.0).fit(ds).n_modes == 8


# ---------------------------------------------------------------------------------------------
# The built-in Navier–Stokes data (romexp.data.synthetic): tiny grid, short spans, 10-min snapshots.
# The physical fields satisfy dv/dt = -(v.grad)v + D v + f - G grad p exactly (periodic, with
# inner_product_weights = 1/G), so the Galerkin RHS at the projected coefficients must equal the
# projected time derivative up to POD truncation and the O(dt^2) central difference.
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ns_data():
    from romexp.data.synthetic import NavierStokesSource

    src = NavierStokesSource(
        nx=12,
        ny=12,
        nz=8,
        spinup_h=72.0,
        train_days=1.0,
        test_hours=6.0,
        gap_h=0.0,
        snapshot_dt_min=10.0,
        use_cache=False,
        progress=False,
    )
    return src.load()


def _rhs_vs_central_difference(model: PODGalerkin, dt: float) -> float:
    a = model.train_coeffs_
    adot = (a[2:] - a[:-2]) / (2 * dt)
    rhs = np.array([model.rhs(x) for x in a[1:-1]])
    return float(np.linalg.norm(rhs - adot) / np.linalg.norm(adot))


def test_galerkin_rhs_matches_projected_time_derivative_of_ns_data(ns_data):
    dt = ns_data.dt_s
    model = PODGalerkin(n_modes=10).fit(ns_data.train)
    err = _rhs_vs_central_difference(model, dt)
    assert err < 1e-3, f"relative error of the Galerkin RHS vs d a/dt: {err:.2e}"  # measured 2.8e-4
    # the component weights are what makes the dropped pressure term vanish: with unit
    # weights the same comparison fails completely (measured relative error ~1.6)
    ds = ns_data.train.copy()
    ds.attrs = {k: v for k, v in ds.attrs.items() if k != "inner_product_weights"}
    assert _rhs_vs_central_difference(PODGalerkin(n_modes=10).fit(ds), dt) > 0.3


def test_galerkin_forecast_beats_persistence_on_ns_data(ns_data):
    from romexp.data.contract import stack_velocity

    dt = ns_data.dt_s
    model = PODGalerkin(n_modes=10).fit(ns_data.train)
    pers = Persistence(n_modes=10).fit(ns_data.train)
    X = stack_velocity(ns_data.test)
    a_true = model.basis_.project(X)
    np.testing.assert_allclose(a_true, pers.basis_.project(X), atol=1e-10)  # same basis
    leads = (1, 3, 6)  # 10, 30, 60 min
    starts = range(0, a_true.shape[0] - max(leads), 2)
    err_m, err_p, fld_m, fld_p, floor = ({lead: [] for lead in leads} for _ in range(5))
    for s in starts:
        fm = model.forecast(a_true[s], dt, max(leads))
        fp = pers.forecast(a_true[s], dt, max(leads))
        for lead in leads:
            err_m[lead].append(np.sum((fm[lead] - a_true[s + lead]) ** 2))
            err_p[lead].append(np.sum((fp[lead] - a_true[s + lead]) ** 2))
            fld_m[lead].append(np.mean((model.basis_.reconstruct(fm[lead])[:2] - X[s + lead, :2]) ** 2))
            fld_p[lead].append(np.mean((model.basis_.reconstruct(fp[lead])[:2] - X[s + lead, :2]) ** 2))
            floor[lead].append(np.mean((model.basis_.reconstruct(a_true[s + lead])[:2] - X[s + lead, :2]) ** 2))
    assert model.n_blowups_ == 0
    for lead in leads:
        rm, rp = np.sqrt(np.mean(err_m[lead])), np.sqrt(np.mean(err_p[lead]))
        assert rm < 0.25 * rp, (lead, rm, rp)  # measured 0.011/0.135, 0.034/0.405, 0.073/0.806 m/s
        # (u, v) field RMSE (m/s), which includes the truncation error of the 10 modes (the
        # floor: the RMSE of the projected truth) shared by both models
        fm_, fp_, fl_ = (np.sqrt(np.mean(e[lead])) for e in (fld_m, fld_p, floor))
        assert fm_ < fp_, (lead, fm_, fp_)
        assert fm_**2 - fl_**2 < 0.25 * (fp_**2 - fl_**2), (lead, fm_, fp_, fl_)  # measured <= 0.05
