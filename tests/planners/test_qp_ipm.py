"""QP components of the condensed MPC problem (romexp.planners.qp): the numba IPM against its
NumPy statement (the oracle, here) and against CasADi's qpOASES / daqp; shorthands and errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg.lapack import dpotrf, dpotrs

from romexp.planners import SQPPlanner
from romexp.planners.qp import QPResult, QPSolver, resolve_qp
from romexp.planners.qp.conic import ConicQP
from romexp.planners.qp.ipm import CumsumIPM
from romexp.planners.qp.ipm_kernel import BACKEND


def numpy_ipm(H, g, lx, ux, la, ua, c, tol=1e-8, max_iter=50):
    """The IPM of romexp.planners.qp.ipm_kernel in NumPy/LAPACK (vectorised, formed G x, G'v)."""
    N = g.size
    sign = np.array([1.0, -1.0, 1.0, -1.0])[:, None]
    hv = np.stack([ux, -lx, ua, -la])  # (4, N)
    m = 4 * N
    imax = np.maximum.outer(np.arange(N), np.arange(N))

    def Gx(x):
        ax = c * np.cumsum(x)
        return sign * np.stack([x, x, ax, ax])

    def Gt(v):
        return v[0] - v[1] + c * np.cumsum((v[2] - v[3])[::-1])[::-1]

    def alpha(v, dv):
        r = float((-dv / v).max())
        return 1.0 if r <= 1.0 else 1.0 / r

    x = np.zeros(N)
    if not (np.all(np.isfinite(hv)) and np.all(np.isfinite(g)) and np.all(np.isfinite(H))):
        return x, 0, False
    s, z = np.maximum(hv, 1.0), np.ones((4, N))
    hn, gn = tol * (1.0 + np.abs(hv).max()), tol * (1.0 + np.abs(g).max())
    for it in range(1, max_iter + 1):
        rd = H @ x + g + Gt(z)
        rp = Gx(x) + s - hv
        mu = float(np.vdot(s, z)) / m
        erd, erp = np.abs(rd).max(), np.abs(rp).max()
        if erp <= hn and ((mu <= 1e-2 * tol and erd <= gn) or (mu <= 1e-4 * tol and erd <= 100 * gn)):
            return x, it, True
        d = z / s
        M = H + c * c * np.cumsum((d[2] + d[3])[::-1])[::-1][imax]
        M[np.diag_indices(N)] += d[0] + d[1]
        L, info = dpotrf(M, lower=1, clean=0)
        if info != 0:
            M[np.diag_indices(N)] += 1e-10 * np.max(np.diag(M))
            L, info = dpotrf(M, lower=1, clean=0)
            if info != 0:
                return x, it, bool(mu <= 1e3 * tol and erd <= 1e3 * gn and erp <= 1e3 * hn)

        def newton(r3, s=s, z=z, d=d, rp=rp, rd=rd, L=L):  # this iteration's state, bound explicitly
            t = (r3 + z * rp) / s
            dx = dpotrs(L, -rd - Gt(t), lower=1)[0]
            gdx = Gx(dx)
            return dx, -rp - gdx, t + d * gdx

        dx, ds, dz = newton(-s * z)  # affine predictor
        ap, ad = alpha(s, ds), alpha(z, dz)
        sigma = (float(np.vdot(s + ap * ds, z + ad * dz)) / m / mu) ** 3
        dx, ds, dz = newton(sigma * mu - s * z - ds * dz)  # centring + corrector
        ap, ad = 0.99 * alpha(s, ds), 0.99 * alpha(z, dz)
        x, s, z = x + ap * dx, s + ap * ds, z + ad * dz
    return x, max_iter, False


def random_qps(n, c, count, seed=5):
    """Condensed QPs: SPD H (well / badly conditioned), random g, bounds around a random u."""
    rng = np.random.default_rng(seed)
    for trial in range(count):
        B = rng.standard_normal((n, n))
        H = B @ B.T / n + (1e-6 if trial % 2 else 0.1) * np.eye(n)
        u = np.clip(rng.uniform(-1.5, 1.5, n), -1, 1)
        zc = 0.5 + c * np.cumsum(u)
        yield H, 3 * rng.standard_normal(n), -1 - u, 1 - u, -zc, 1.0 - zc


def _objective(H, g, x):
    return 0.5 * x @ H @ x + g @ x


def test_numba_ipm_equals_the_numpy_oracle_to_round_off():
    n, c = 30, 0.05
    ipm = CumsumIPM()
    ipm.setup(n, c)
    for qp in random_qps(n, c, 6):
        res = ipm.solve(*qp)
        x0, it0, ok0 = numpy_ipm(*qp, c)
        assert res.ok and ok0 and res.iterations == it0
        np.testing.assert_allclose(res.x, x0, rtol=0, atol=1e-9)


def test_ipm_solution_is_optimal_like_qpoases_and_daqp():
    n, c = 30, 0.05
    solvers = {name: resolve_qp(name) for name in ("ipm", "qpoases", "daqp")}
    for s in solvers.values():
        s.setup(n, c)
    for H, g, lbx, ubx, lba, uba in random_qps(n, c, 4, seed=7):
        res = {k: s.solve(H, g, lbx, ubx, lba, uba) for k, s in solvers.items()}
        assert all(r.ok for r in res.values())
        x = res["ipm"].x
        f = {k: _objective(H, g, r.x) for k, r in res.items()}
        assert f["ipm"] == pytest.approx(f["qpoases"], rel=1e-6, abs=1e-9)
        assert f["ipm"] == pytest.approx(f["daqp"], rel=1e-6, abs=1e-9)
        assert np.all(x >= lbx - 1e-9) and np.all(x <= ubx + 1e-9)
        z = c * np.cumsum(x)
        assert np.all(z >= lba - 1e-9) and np.all(z <= uba + 1e-9)


def test_ipm_unconstrained_minimum_when_the_bounds_are_inactive():
    rng = np.random.default_rng(1)
    n = 12
    B = rng.standard_normal((n, n))
    H = B @ B.T + np.eye(n)
    g = 0.1 * rng.standard_normal(n)
    ipm = CumsumIPM(tol=1e-10)
    ipm.setup(n, 0.01)
    big = np.full(n, 1e3)
    res = ipm.solve(H, g, -big, big, -big, big)
    assert res.ok
    np.testing.assert_allclose(res.x, np.linalg.solve(H, -g), atol=1e-8)


def test_non_finite_data_is_a_failure_not_an_exception():
    n, c = 8, 0.1
    H, _, *b = next(random_qps(n, c, 1))
    for qp in (CumsumIPM(), ConicQP("daqp")):
        qp.setup(n, c)
        res = qp.solve(H, np.full(n, np.nan), *b)
        assert isinstance(res, QPResult) and not res.ok
    _, it, ok = numpy_ipm(H, np.full(n, np.nan), *b, c)
    assert not ok and it == 0


def test_iteration_limit_reports_not_converged():
    n, c = 20, 0.05
    qp = next(random_qps(n, c, 1))
    ipm = CumsumIPM(max_iter=2)
    ipm.setup(n, c)
    res = ipm.solve(*qp)
    assert not res.ok and res.iterations == 2 and res.status == "not converged"


def test_backend_is_recorded():
    import numba

    ipm = CumsumIPM()
    ipm.setup(4, 0.1)
    assert BACKEND == f"numba {numba.__version__}" and ipm.backend_ == BACKEND


def test_shorthands_components_and_errors():
    assert isinstance(resolve_qp("ipm"), CumsumIPM)
    assert resolve_qp("osqp").plugin == "osqp"
    own = CumsumIPM(tol=1e-6)
    assert resolve_qp(own) is own
    built = resolve_qp({"_target_": "romexp.planners.qp.conic.ConicQP", "plugin": "qpoases"})
    assert isinstance(built, ConicQP) and built.plugin == "qpoases"
    with pytest.raises(ValueError, match=r"qp='qpOASES': not a QP solver; use one of ipm, qpoases"):
        resolve_qp("qpOASES")
    with pytest.raises(ValueError, match=r"qp.plugin='gurobi': not a supported CasADi conic plugin; use one of"):
        ConicQP("gurobi")
    with pytest.raises(ValueError, match=r"qp.tol must be > 0"):
        CumsumIPM(tol=0.0)
    with pytest.raises(ValueError, match=r"qp.max_iter must be an integer >= 1"):
        CumsumIPM(max_iter=0)
    with pytest.raises(ValueError, match=r"needs a _target_"):
        resolve_qp({"plugin": "daqp"})


class _CountingQP(CumsumIPM):
    """A user's QP component: needs only setup and solve (here: the IPM, counting its calls)."""

    def setup(self, n: int, c: float) -> None:
        super().setup(n, c)
        self.calls_ = 0

    def solve(self, *args) -> QPResult:
        self.calls_ += 1
        return super().solve(*args)


def test_a_new_qp_component_plugs_into_the_planner_and_gives_the_same_plan():
    from helpers.mpc_case import coeffs, make

    own = _CountingQP()
    assert isinstance(own, QPSolver)
    x0 = np.array([0.0, 0.0, 21.5e3])
    p_own = make(SQPPlanner, qp=own, n_starts=1, n_level_starts=0)
    p_daqp = make(SQPPlanner, qp=ConicQP("daqp"), n_starts=1, n_level_starts=0)
    r_own, r_daqp = p_own.plan(x0, 0.0, coeffs()), p_daqp.plan(x0, 0.0, coeffs())
    assert r_own.success and r_daqp.success
    assert p_own._qps["warm"].calls_ + p_own._qps["hold"].calls_ >= r_own.info["total_iterations"] > 0
    assert own.__dict__.get("calls_") is None  # the planner works on copies, one per start
    np.testing.assert_allclose(r_own.u, r_daqp.u, atol=1e-5)
    assert r_own.cost == pytest.approx(r_daqp.cost, rel=1e-7)
    assert p_own.stats["qp_backend"] == BACKEND and "daqp" in p_daqp.stats["qp_backend"]
