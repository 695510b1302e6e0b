"""Timing of the MPC planners on a synthetic basis (not a test; run by hand).

    .venv/bin/python benchmarks/planners_timing.py [--steps 40] [--grid 32 32 16] [--modes 10]

A nominal closed loop: the coefficients follow smooth random sinusoids in time, each plan
gets them with a forecast error growing like sqrt(lead) to ``--forecast-error`` at the
horizon end and redrawn every step (as an estimator's forecast changes), the agent moves to
the first predicted position of each plan (dt = 600 s); every planner is timed per call
(wall and CPU p50/p95, the first call excluded), with SQP iterations and multistart statistics.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from romexp.data.grid import Grid
from romexp.interfaces import PlanningContext
from romexp.planners.mpc import RTIPlanner, SQPPlanner
from romexp.rom.basis import ModalBasis


def random_basis(nx=32, ny=32, nz=16, r=10, seed=0):
    rng = np.random.default_rng(seed)
    g = Grid(x=np.linspace(-5e5, 5e5, nx), y=np.linspace(-5e5, 5e5, ny), z=np.linspace(15e3, 30e3, nz))
    Z, Y, X = np.meshgrid((g.z - 15e3) / 15e3, g.y / 5e5, g.x / 5e5, indexing="ij")

    def smooth():
        f = np.zeros_like(X)
        for _ in range(6):
            kx, ky, kz = rng.uniform(0.5, 3, 3)
            ph = rng.uniform(0, 2 * np.pi, 3)
            f += (rng.standard_normal() * np.cos(kx * X * np.pi + ph[0]) * np.cos(ky * Y * np.pi + ph[1])
                  * np.cos(kz * Z * np.pi + ph[2]))
        return f / np.sqrt(np.mean(f**2))

    mean = np.stack([10 * np.tanh((Z - 0.5) * 6) + 3 * smooth(), 3 * smooth()])
    modes = np.stack([np.stack([smooth(), smooth()]) for _ in range(r)])
    return ModalBasis(g, ("u", "v"), np.ones(2), mean, modes, np.ones(r))


def coeff_path(r, n, dt, seed=1):
    rng = np.random.default_rng(seed)
    amp = rng.uniform(1, 4, r)
    per = rng.uniform(6, 48, r) * 3600
    ph = rng.uniform(0, 2 * np.pi, r)
    t = np.arange(n) * dt
    return amp * np.sin(2 * np.pi * t[:, None] / per + ph)


def run(planner, basis, N, steps, dt=600.0, seed=0, forecast_error=1.0):
    rng = np.random.default_rng(seed)
    ctx = PlanningContext(basis=basis, dt=dt, n_steps=N, target=np.array([0.0, 0.0]), z_min=16e3, z_max=29e3,
                          u_max=1.0, radius=5e4)
    t0 = time.perf_counter()
    planner.setup(ctx)
    t_setup = time.perf_counter() - t0
    A = coeff_path(basis.n_modes, steps + N + 1, dt, seed + 1)
    x = np.array([rng.uniform(-3e5, 3e5), rng.uniform(-3e5, 3e5), rng.uniform(18e3, 27e3)])
    lead = np.sqrt(np.arange(N + 1) / N)[:, None]
    times, cpu, its, fails = [], [], [], 0
    for k in range(steps):
        # the forecast differs from step to step as an estimator would make it: error growing
        # with the lead time, redrawn at every sampling instant
        forecast = A[k:k + N + 1] + forecast_error * lead * rng.standard_normal((1, basis.n_modes))
        c0 = time.process_time()
        res = planner.plan(x, k * dt, forecast)
        cpu.append(time.process_time() - c0)
        times.append(res.solve_time_s)
        its.append(res.iterations)
        fails += not res.success
        x = res.x[1]
    times, cpu = np.array(times), np.array(cpu)
    return dict(setup=t_setup, p50=np.median(times[1:]), p95=np.percentile(times[1:], 95), first=times[0],
                cpu50=np.median(cpu[1:]), cpu95=np.percentile(cpu[1:], 95), cpu_total=cpu.sum(),
                total=times.sum(), its=np.mean(its[1:]), fails=fails, dist_km=np.hypot(x[0], x[1]) / 1e3,
                stats=getattr(planner, "stats", {}))


def breakdown(basis, Ns, reps=30):
    """CPU time (ms) of the pieces of one exact-Hessian SQP iteration, per horizon."""
    from romexp.planners.mpc import _single_thread_blas

    for N in Ns:
        p = SQPPlanner(horizon_h=N / 6, n_starts=0)
        p.setup(PlanningContext(basis=basis, dt=600.0, n_steps=N, target=np.zeros(2), z_min=16e3, z_max=29e3,
                                u_max=1.0, radius=5e4))
        A = np.ascontiguousarray(coeff_path(basis.n_modes, N, 600.0).T)
        x0n, u = np.array([1.0, 1.0, 0.5]), np.sin(np.arange(N) / 5)
        X, _ = p._rollout(x0n, u, A)
        grad, H = p._qp_data(X, u, A, "exact")
        lb, ub = p._zbounds(0.5)
        zc = 0.5 + p.Az @ u

        def tm(f):
            f()
            c0 = time.process_time()
            for _ in range(reps):
                f()
            return (time.process_time() - c0) / reps * 1e3

        with _single_thread_blas():
            t = dict(rollout=tm(lambda: p._rollout(x0n, u, A)), jacobian=tm(lambda: p._jac(X[:, :N], A)),
                     curvature=tm(lambda: p._curvature("exact")(X[:, :N], A, np.ones((2, N)))),
                     qp_data_gn=tm(lambda: p._qp_data(X, u, A, "gauss-newton")),
                     qp_data_exact=tm(lambda: p._qp_data(X, u, A, "exact")),
                     eigh=tm(lambda: np.linalg.eigh(H)),
                     qp=tm(lambda: p._qp(h=H, g=grad, a=p.Az, lba=lb - zc, uba=ub - zc, lbx=-1 - u, ubx=1 - u)))
        t["numpy_in_qp_data"] = t["qp_data_exact"] - t["jacobian"] - t["curvature"]
        print(f"N={N:3d} " + " ".join(f"{k} {v:.3f}" for k, v in t.items()) + "  (ms CPU)", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--grid", type=int, nargs=3, default=[32, 32, 16])
    ap.add_argument("--modes", type=int, default=10)
    ap.add_argument("--N", type=int, nargs="*", default=[9, 18, 36, 72])
    ap.add_argument("--planners", nargs="*", default=["sqp", "sqp-ms1", "sqp-warm", "rti"])
    ap.add_argument("--breakdown", action="store_true", help="time the pieces of one SQP iteration")
    ap.add_argument("--forecast-error", type=float, default=1.0, help="coefficient error at the horizon end")
    a = ap.parse_args()
    basis = random_basis(*a.grid, r=a.modes)
    makers = {
        "sqp": lambda h: SQPPlanner(h),                               # defaults: multistart every 6th plan
        "sqp-ms1": lambda h: SQPPlanner(h, multistart_every=1),       # multistart at every plan
        "sqp-warm": lambda h: SQPPlanner(h, n_starts=0),              # warm start only
        "sqp-warm-it4": lambda h: SQPPlanner(h, n_starts=0, max_iter=4),
        "sqp-gn-warm": lambda h: SQPPlanner(h, n_starts=0, hessian="gauss-newton"),
        "sqp-daqp": lambda h: SQPPlanner(h, n_starts=0, qpsol="daqp"),
        "sqp-deg2": lambda h: SQPPlanner(h, n_starts=0, spline_degree=2),
        "rti": lambda h: RTIPlanner(h),
        "rti-exact": lambda h: RTIPlanner(h, hessian="exact"),
    }
    if a.breakdown:
        breakdown(basis, a.N)
        raise SystemExit
    for N in a.N:
        for name in a.planners:
            r = run(makers[name](N * 600.0 / 3600.0), basis, N, a.steps, forecast_error=a.forecast_error)
            st = r["stats"]
            ms = f"ms_changed {st.get('multistart_changed', 0)}/{st.get('multistart_runs', 0)}"
            if "profile_switch" in st:
                ms += f" switch {st['profile_switch']}"
            print(f"N={N:3d} {name:9s} setup {r['setup']:.3f}s first {r['first']*1e3:7.1f}ms p50 {r['p50']*1e3:7.2f}ms "
                  f"p95 {r['p95']*1e3:7.2f}ms | cpu p50 {r['cpu50']*1e3:7.2f}ms p95 {r['cpu95']*1e3:7.2f}ms "
                  f"total {r['cpu_total']:.2f}s | its {r['its']:5.2f} fails {r['fails']} "
                  f"d_end {r['dist_km']:6.1f}km {ms} "
                  f"winners {st.get('winner', {})}", flush=True)
