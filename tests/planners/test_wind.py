"""The smooth CasADi wind interpolant of romexp.planners.wind."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from romexp.data.grid import Grid
from romexp.planners.wind import WindInterpolant
from romexp.rom.basis import ModalBasis


def _grid(nx=11, ny=9, nz=8):
    # deliberately different sizes and a non-uniform z axis so that a transposed layout fails
    z = 15e3 + 15e3 * np.linspace(0, 1, nz) ** 1.3
    return Grid(x=np.linspace(-5e5, 5e5, nx), y=np.linspace(-4e5, 4e5, ny), z=z)


def _mesh(g):
    Z, Y, X = np.meshgrid(g.z, g.y, g.x, indexing="ij")
    return X, Y, Z


def _basis(g, mean, modes, components=("u", "v")):
    r = modes.shape[0]
    return ModalBasis(g, components, np.ones(len(components)), mean, modes, np.ones(r))


def _linear(X, Y, Z):
    """Fields linear in x, y, z with distinct slopes per axis and component (km / 10 km units)."""
    xs, ys, zs = X / 1e5, Y / 1e5, (Z - 2e4) / 1e4
    mean = np.stack([1.0 * xs + 2.0 * ys + 3.0 * zs + 0.5, -0.7 * xs + 0.2 * ys - 1.5 * zs])
    m1 = np.stack([0.3 * xs - 1.1 * zs, 2.0 * ys + 0.4])
    m2 = np.stack([-ys + 0.25 * zs, 0.9 * xs - 0.6 * ys + 2.2 * zs])
    return mean, np.stack([m1, m2])


def test_reproduces_grid_values_of_a_rough_field():
    g = _grid()
    rng = np.random.default_rng(0)
    mean = rng.standard_normal((2,) + g.shape)
    modes = rng.standard_normal((3, 2) + g.shape)
    W = WindInterpolant.build(_basis(g, mean, modes))
    X, Y, Z = _mesh(g)
    pts = np.stack([X, Y, Z], -1).reshape(-1, 3)
    a = np.array([0.7, -1.3, 2.0])
    ref = (mean + np.tensordot(a, modes, 1)).reshape(2, -1).T
    np.testing.assert_allclose(W(pts, a), ref, atol=1e-9)
    # the table columns are [mean, mode 1, ...], rows (u, v)
    k = 123
    T = np.asarray(W.table(pts[k]))
    np.testing.assert_allclose(T[:, 0], mean.reshape(2, -1)[:, k], atol=1e-9)
    np.testing.assert_allclose(T[:, 2], modes[1].reshape(2, -1)[:, k], atol=1e-9)


def test_linear_field_exact_off_grid_and_axes_not_swapped():
    g = _grid()
    X, Y, Z = _mesh(g)
    mean, modes = _linear(X, Y, Z)
    W = WindInterpolant.build(_basis(g, mean, modes))
    rng = np.random.default_rng(1)
    p = np.column_stack(
        [rng.uniform(-4.9e5, 4.9e5, 50), rng.uniform(-3.9e5, 3.9e5, 50), rng.uniform(15.1e3, 29.9e3, 50)]
    )
    a = np.array([1.7, -0.4])
    xs, ys, zs = p[:, 0] / 1e5, p[:, 1] / 1e5, (p[:, 2] - 2e4) / 1e4
    u = (1.0 * xs + 2.0 * ys + 3.0 * zs + 0.5) + a[0] * (0.3 * xs - 1.1 * zs) + a[1] * (-ys + 0.25 * zs)
    v = (-0.7 * xs + 0.2 * ys - 1.5 * zs) + a[0] * (2.0 * ys + 0.4) + a[1] * (0.9 * xs - 0.6 * ys + 2.2 * zs)
    np.testing.assert_allclose(W(p, a), np.column_stack([u, v]), atol=1e-8)
    # the Jacobian is the exact slope (d/dx, d/dy, d/dz) everywhere, not only at nodes
    x = ca.SX.sym("x", 3)
    J = ca.Function("J", [x], [ca.jacobian(W.function(x, a), x)])
    Jp = np.asarray(J(p[7]))
    du = np.array([1.0 + a[0] * 0.3, 2.0 - a[1], 3.0 - 1.1 * a[0] + 0.25 * a[1]]) / np.array([1e5, 1e5, 1e4])
    np.testing.assert_allclose(Jp[0], du, rtol=1e-7)


def test_gradient_is_continuous_across_grid_planes():
    """A cubic spline reproduces a quadratic in z exactly: d/dz matches on both sides of a node."""
    g = _grid()
    X, _Y, Z = _mesh(g)
    zs = (Z - 2e4) / 1e4
    mean = np.stack([zs**2 + 0.1 * X / 1e5, np.zeros_like(zs)])
    W = WindInterpolant.build(_basis(g, mean, np.zeros((1, 2) + g.shape)))
    x = ca.SX.sym("x", 3)
    J = ca.Function("J", [x], [ca.jacobian(W.function(x, ca.DM.zeros(1)), x)])
    zk = g.z[4]
    for dz in (-1.0, 1.0):
        z = zk + dz
        dudz = float(np.asarray(J([1e4, 2e4, z]))[0, 2])
        assert dudz == pytest.approx(2 * (z - 2e4) / 1e8, rel=1e-6, abs=1e-12)


def test_outside_the_box_is_clamped_to_the_faces():
    g = _grid()
    X, Y, Z = _mesh(g)
    mean, modes = _linear(X, Y, Z)
    W = WindInterpolant.build(_basis(g, mean, modes))
    a = np.array([0.3, 0.2])
    outside = np.array([[7e5, -6e5, 35e3], [-9e5, 1e5, 10e3]])
    np.testing.assert_allclose(W(outside, a), W(g.clamp(outside), a), atol=1e-10)
    x = ca.SX.sym("x", 3)
    J = np.asarray(ca.Function("J", [x], [ca.jacobian(W.function(x, a), x)])(outside[0]))
    np.testing.assert_allclose(J, 0.0, atol=1e-15)


def test_small_axes_fall_back_to_lower_degree_and_three_components():
    g = Grid(x=np.linspace(-1e5, 1e5, 5), y=np.linspace(-1e5, 1e5, 4), z=np.array([15e3, 20e3, 30e3]))
    X, Y, Z = _mesh(g)
    mean = np.stack([X / 1e5 + Z / 1e4, Y / 1e5, np.full_like(X, 99.0)])  # w must be ignored
    W = WindInterpolant.build(_basis(g, mean, np.zeros((1, 3) + g.shape), components=("u", "v", "w")))
    assert W.degree == (3, 3, 2)
    p = np.array([[3e4, -2e4, 17e3]])
    np.testing.assert_allclose(W(p, [0.0]), [[0.3 + 1.7, -0.2]], atol=1e-9)


def test_rollout_helper_is_explicit_euler():
    g = _grid()
    X, Y, Z = _mesh(g)
    mean, modes = _linear(X, Y, Z)
    W = WindInterpolant.build(_basis(g, mean, modes))
    rng = np.random.default_rng(2)
    u = rng.uniform(-1, 1, 6)
    C = rng.standard_normal((7, 2))
    dt = 600.0
    x = np.array([1e4, -2e4, 21e3])
    ref = [x]
    for i in range(6):
        v = W(x[None], C[i])[0]
        x = x + dt * np.array([v[0], v[1], u[i]])
        ref.append(x)
    np.testing.assert_allclose(W.rollout(ref[0], u, C, dt), np.array(ref), rtol=1e-12, atol=1e-6)


def test_derivatives_match_casadi():
    """WindInterpolant.derivatives (the numba kernel: value, Jacobian, Hessian) == the CasADi spline's,
    inside, on the faces (CasADi's clamp gives derivative 1/2 there) and outside."""
    rng = np.random.default_rng(7)
    g = _grid()
    mean = rng.standard_normal((2,) + g.shape)
    modes = rng.standard_normal((3, 2) + g.shape)
    for degree in (3, 2):
        W = WindInterpolant.build(_basis(g, mean, modes), degree=degree)
        pos, a = ca.SX.sym("p", 3), ca.SX.sym("a", 3)
        w = W.function(pos, a)
        F = ca.Function("F", [pos, a], [w, ca.jacobian(w, pos), ca.hessian(w[0], pos)[0], ca.hessian(w[1], pos)[0]])
        P = np.column_stack([rng.uniform(-6e5, 6e5, 25), rng.uniform(-5e5, 5e5, 25), rng.uniform(14e3, 31e3, 25)])
        P[0] = [g.x[0], 1e4, 2e4]
        P[1] = [1e4, g.y[-1], g.z[-1]]
        P[2] = [g.x[3], g.y[4], g.z[2]]  # a grid node
        A = rng.standard_normal((25, 3))
        E = np.column_stack([np.ones(25), A])
        v, J, H = W.derivatives(P, E)
        for i in range(25):
            r = [np.asarray(o) for o in F(P[i], A[i])]
            np.testing.assert_allclose(v[i], r[0].ravel(), rtol=1e-10, atol=1e-12 * np.abs(v).max())
            np.testing.assert_allclose(J[i], r[1], rtol=1e-9, atol=1e-12 * np.abs(J).max())
            np.testing.assert_allclose(H[i, 0], r[2], rtol=1e-9, atol=1e-12 * np.abs(H).max())
            np.testing.assert_allclose(H[i, 1], r[3], rtol=1e-9, atol=1e-12 * np.abs(H).max())
        _, J1, H1 = W.derivatives(P, E, order=1)
        assert H1 is None
        np.testing.assert_allclose(J1, J, rtol=1e-12, atol=0)
        with pytest.raises(ValueError, match="order must be 0, 1 or 2"):
            W.derivatives(P, E, order=3)
        with pytest.raises(ValueError, match=r"ext \(n, 4\)"):
            W.derivatives(P, E[:, :3])


def test_build_is_remembered_by_the_basis_content():
    from romexp.planners import wind as wm

    g = _grid()
    rng = np.random.default_rng(3)
    mean = rng.standard_normal((2,) + g.shape)
    modes = rng.standard_normal((2, 2) + g.shape)
    wm._BUILT.clear()
    W1 = WindInterpolant.build(_basis(g, mean, modes))
    assert WindInterpolant.build(_basis(g, mean.copy(), modes.copy())) is W1  # same content: one build
    assert WindInterpolant.build(_basis(g, mean, modes), degree=1) is not W1  # another degree
    modes2 = modes.copy()
    modes2[1, 0, 2, 3, 4] += 1e-9
    W2 = WindInterpolant.build(_basis(g, mean, modes2))
    assert W2 is not W1 and not np.array_equal(W2.coef, W1.coef)
    fresh = WindInterpolant._build(_basis(g, mean, modes), 3, "wind")  # the remembered one is a build's result
    np.testing.assert_array_equal(fresh.coef, W1.coef)
    pts = np.array([[1e4, -2e4, 2e4], [3e5, 1e5, 2.5e4]])
    np.testing.assert_array_equal(fresh(pts, np.array([0.3, -0.2])), W1(pts, np.array([0.3, -0.2])))
