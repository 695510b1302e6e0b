"""romexp benchmark: the closed loop per planner and horizon beside the paper's run times.

    make bench                                   # = .venv/bin/python benchmarks/bench.py
    make bench ARGS="--quick"                    # 1 repeat, 1.5 h and 12 h, no paper-sized build
    .venv/bin/python benchmarks/bench.py --repeats 5 --horizons 6 12 --planners rti sqp
    .venv/bin/python benchmarks/bench.py --reference run        # compute the missing J_cl references
    .venv/bin/python benchmarks/bench.py --profile rti:12       # cProfile of one closed loop
    .venv/bin/python benchmarks/bench.py --breakdown 72         # pieces of one SQP iteration
    .venv/bin/python benchmarks/bench.py --dp                   # single DP plans at 6 h (p50/p95)
    .venv/bin/python benchmarks/bench.py --overhead             # per-job overhead rows only

What is measured (one table):
- every row runs the SAME closed loop: the default configuration (romexp/conf/: built-in
  Navier-Stokes data, POD-Galerkin ROM, EKF, station-keeping scenario, 24 h at 10 min = 144
  replans) with the same seed; only the planner and its horizon change. The planners are the
  configured defaults (romexp/conf/planner/<name>.yaml) with ``horizon_h`` set.
- loop s: the closed loop's own wall time (``runtime_s``: estimation + forecast + planning +
  simulation, planner set-up excluded), the median of ``--repeats`` runs (this machine is
  shared and noisy); setup s: the planner's set-up (spline, CasADi functions, QP solvers) and
  the loop's tables, median; cpu s: process CPU time of the whole run, median.
- per-solve p50/p95/max (ms, wall) pooled over the repeats; solver failures; TWR50; d_f (km);
  J_cl, the closed-loop cost actually incurred (``romexp.metrics.closed_loop_cost``: mean over
  the 144 steps of w_p ||x_h - x_ref||^2 / L^2 + w_u (u/u_max)^2 with the planners' default
  weights), and J_cl / J_ref with J_ref the reference planner's (``sqp-ref``: the SQP with cold
  starts at EVERY plan, 3 profiles + 5 level starts, tight tolerances; computed once with
  ``--reference run`` and cached in outputs/cache/bench_reference_*.json).
- paper s: the paper's MATLAB run time of the 24 h loop (6-core laptop) and paper/ours.
- build times: data load from the cache (generation only when the cache is cold, or with
  ``--regenerate-data`` into a temporary folder), POD, Galerkin operators (default data, and a
  paper-sized ERA5-format set: 36 days hourly on the paper's 9 x 9 x 7 grid), EKF step and
  ROM forecast (median per call).
- per-job overhead (benchmarks/overhead.py): the process time of one 1-h scenario ``romexp``
  job split into imports, tracking, figures, forecast skill and the loop, and a sweep job's
  defaults against a single run's.
Timings are never asserted; the numbers are what this machine gave, with ``uptime`` printed.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import hashlib
import io
import json
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PAPER_RT_S = {1.5: 67.0, 3.0: 217.0, 6.0: 697.0, 12.0: 1983.0}
"""The paper's run time of the 24 h closed loop (144 replans at 10 min), MATLAB, 6-core laptop."""

REFERENCE = {
    "multistart_every": 1,
    "n_starts": 3,
    "n_level_starts": 5,
    "n_screen": 0,
    "max_iter": 100,
    "tol": 1e-6,
    "tol_cost": 1e-9,
    "warm_max_iter": None,
    "hessian": "exact",
}
"""``sqp-ref``: the SQP of conf/planner/sqp.yaml solved to convergence from many starts at every plan."""

PLANNERS = {
    "rti": ("rti", {}),
    "sqp": ("sqp", {}),
    "sqp-ref": ("sqp", REFERENCE),
    "hold": ("hold", {}),
    "greedy": ("greedy", {}),
    "dp": ("dp", {}),
}


def _conf(group: str, name: str, **over):
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(ROOT / "romexp" / "conf" / group / f"{name}.yaml")
    cfg.pop("defaults", None)  # nested groups (scenario/actuator): their class defaults apply
    for k, v in over.items():
        cfg[k] = v
    return instantiate(cfg, _convert_="all")


def _median(xs):
    return float(np.median(np.asarray(xs, float))) if len(xs) else float("nan")


def _timed(f, *a, **k):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f(*a, **k)
    return out, time.perf_counter() - t0, time.process_time() - c0


def load_default_data(regenerate: bool = False):
    """(data, info): the cached default data set; its load time, and the generation time when
    the cache was cold (or when ``regenerate``: a fresh generation into a temporary folder)."""
    from romexp.data.synthetic import NavierStokesSource

    src = NavierStokesSource(progress=False)
    info = {"cache_key": src.cache_key()}
    cold = not src.cache_path().exists()
    data, wall, _ = _timed(src.load)
    info["load_s" if not cold else "generate_s"] = wall
    if cold:  # now it is cached: time the cached load too
        data, info["load_s"], _ = _timed(src.load)
    if regenerate:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = NavierStokesSource(progress=False, cache_dir=tmp)
            _, info["generate_s"], _ = _timed(fresh.load)
    return data, info


def build_times(data, repeats: int) -> dict:
    """POD and Galerkin operator build times (median of repeats) on ``data.train``."""
    from romexp.data.contract import stack_velocity
    from romexp.rom.galerkin import dataset_force, dataset_viscosity, galerkin_operators
    from romexp.rom.pod import pod_from_dataset

    model = _conf("flow_model", "pod_galerkin")
    pod, gal, fit = [], [], []
    for _ in range(repeats):
        basis, w, _ = _timed(pod_from_dataset, data.train, n_modes=model.n_modes_requested, energy=model.energy)
        pod.append(w)
        nu = dataset_viscosity(data.train, model.viscosity_m2ps)
        force = dataset_force(data.train, basis.components)
        _, w, _ = _timed(galerkin_operators, basis, nu, force)
        gal.append(w)
        _, w, _ = _timed(model.fit, data.train)
        fit.append(w)
    X = stack_velocity(data.train, model.basis_.components)
    return {
        "snapshots": int(X.shape[0]),
        "shape": tuple(int(n) for n in X.shape[1:]),
        "pod_s": _median(pod),
        "galerkin_s": _median(gal),
        "fit_s": _median(fit),
        "model": model,
    }


def paper_sized_build(repeats: int) -> dict:
    """Build times on an ERA5-format set of the paper's size: 36 days x 24 h (864 snapshots of
    u, v, w) on the paper's 2 x 2 degree box at 0.25 degrees (9 x 9) and 7 pressure levels,
    written by the tests' synthetic ERA5 writer and read by ``ERA5Source``."""
    sys.path.insert(0, str(ROOT / "tests"))
    from helpers.era5_files import write_days
    from romexp.data.era5 import ERA5Source

    days = [str(np.datetime64("2023-01-01") + np.timedelta64(int(d), "D")) for d in np.arange(0, 72, 2)]
    lat = tuple(np.arange(50.0, 47.99, -0.25))
    lon = tuple(np.arange(-82.0, -79.99, 0.25))
    with tempfile.TemporaryDirectory() as tmp:
        _, t_write, _ = _timed(
            write_days,
            tmp,
            days + ["2023-03-15"],
            hours=tuple(range(24)),
            lat=lat,
            lon=lon,
            levels=(10, 20, 30, 50, 70, 100, 125),
        )
        src = ERA5Source(
            paths=str(Path(tmp) / "*.nc"),
            area=[50.0, -82.0, 48.0, -80.0],
            levels_hpa=[10, 20, 30, 50, 70, 100, 125],
            test_dates=["2023-03-15"],
        )
        data, t_load, _ = _timed(src.load)
        out = build_times(data, repeats)
    out.update({"write_s": t_write, "load_s": t_load})
    return out


def component_times(data, model, scenario, n: int = 72, calls: int = 200) -> dict:
    """Median per-call wall time of the EKF step and the ROM forecast over n steps."""
    from romexp.estimators.noise import initial_covariance
    from romexp.interfaces import Observation
    from romexp.threads import single_thread_blas

    basis = model.basis_
    est = _conf("estimator", "ekf")
    est.reset(model, np.zeros(basis.n_modes), initial_covariance(basis), scenario.dt)
    pos = np.vstack([scenario.sensor_positions(basis.grid), scenario.start(basis.grid)[None]])
    ybar, C = basis.measurement_matrix(pos)
    rng = np.random.default_rng(0)
    ekf, fc = [], []
    with single_thread_blas():
        for k in range(calls):
            obs = Observation(
                t=k * scenario.dt, positions=pos, y=rng.standard_normal(ybar.size), C=C, noise_std=scenario.noise_mps
            )
            t0 = time.perf_counter()
            a = est.step(obs)
            ekf.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            model.forecast(a, scenario.dt, n)
            fc.append(time.perf_counter() - t0)
    # the planners' linearisation: spline wind, Jacobian and Hessian at the n stages of a horizon
    from romexp.planners.wind import WindInterpolant

    W = WindInterpolant.build(basis)
    g = basis.grid
    P = np.column_stack(
        [rng.uniform(g.x[0], g.x[-1], n), rng.uniform(g.y[0], g.y[-1], n), rng.uniform(g.z[0], g.z[-1], n)]
    )
    E = np.column_stack([np.ones(n), model.forecast(a, scenario.dt, n - 1)])
    wd = []
    with single_thread_blas():
        for _ in range(calls):
            t0 = time.perf_counter()
            W.derivatives(P, E, 2)
            wd.append(time.perf_counter() - t0)
    return {
        "ekf_step_ms": 1e3 * _median(ekf[1:]),
        "forecast_ms": 1e3 * _median(fc[1:]),
        "forecast_n": n,
        "wind_derivs_ms": 1e3 * _median(wd[1:]),
    }


def dp_timing(model, scenario, horizon_h: float = 6.0, calls: int = 60, group: str = "dp", **over) -> dict:
    """One DP plan (``planner=<group>``: dp or dp_forward, conf defaults + ``over``) at the horizon:
    wall p50/p95 and CPU median (ms) over ``calls`` plans from varied positions and ROM forecasts (the first, which
    loads the compiled kernels, excluded); the grid size and the setup time."""
    from romexp.sim.step import planning_context

    p = _conf("planner", group, horizon_h=float(horizon_h), **over)
    N = p.horizon_steps(scenario.dt)
    t0 = time.perf_counter()
    p.setup(planning_context(model, scenario, N))
    setup_s = time.perf_counter() - t0
    basis = model.basis_
    rng = np.random.default_rng(0)
    g = basis.grid
    x0 = scenario.start(g)
    wall, cpu, states = [], [], []
    for k in range(calls + 1):
        a0 = rng.standard_normal(basis.n_modes) * np.sqrt(basis.energies)
        coeffs = model.forecast(a0, scenario.dt, N)
        x = x0 + np.array([rng.uniform(-2e5, 2e5), rng.uniform(-2e5, 2e5), 0.0])
        x[2] = rng.uniform(p.z_min, p.z_max)
        w0, c0 = time.perf_counter(), time.process_time()
        res = p.plan(x, k * scenario.dt, coeffs)
        states.append(res.info.get("states", 0))
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    wall, cpu = np.array(wall[1:]) * 1e3, np.array(cpu[1:]) * 1e3
    return {
        "group": group,
        "states": int(max(states)),
        "N": N,
        "grid": tuple(int(n) for n in p.grid_shape),
        "commands": int(p.cmds_.shape[1]),
        "p50_ms": float(np.percentile(wall, 50)),
        "p95_ms": float(np.percentile(wall, 95)),
        "cpu_p50_ms": float(np.median(cpu)),
        "cpu_p95_ms": float(np.percentile(cpu, 95)),
        "setup_s": setup_s,
    }


def print_dp_timing(t: dict) -> None:
    nz, ny, nx = t["grid"]
    label = "DP plan" if t["group"] == "dp" else "forward-DP plan"
    what = f"{t['states']} states at most, " if t["group"] != "dp" else ""
    print(
        f"  {label}, N = {t['N']}        p50 {t['p50_ms']:.1f} ms, p95 {t['p95_ms']:.1f} ms wall "
        f"(CPU p50 {t['cpu_p50_ms']:.1f}, p95 {t['cpu_p95_ms']:.1f} ms; {nx} x {ny} x {nz} nodes, {what}"
        f"{t['commands']} commands; setup {t['setup_s']:.2f} s; planner={t['group']})"
    )


def make_planner(name: str, horizon_h: float):
    group, over = PLANNERS[name]
    return _conf("planner", group, horizon_h=float(horizon_h), **over)


def closed_loop(name: str, horizon_h: float, data, model, scenario, seed: int, profile: bool = False) -> dict:
    """One closed loop of planner ``name``: timings and metrics."""
    from romexp.metrics import compute_metrics
    from romexp.sim import run_closed_loop

    planner = make_planner(name, horizon_h)
    est = _conf("estimator", "ekf")
    prof = cProfile.Profile() if profile else None
    t0, c0 = time.perf_counter(), time.process_time()
    if prof:
        prof.enable()
    res = run_closed_loop(data, model, est, planner, scenario, seed=seed)
    if prof:
        prof.disable()
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = compute_metrics(res)
    out = {
        "loop_s": res.wall_time_s,
        "setup_s": total - res.wall_time_s,
        "cpu_s": cpu,
        "solve_ms": (1e3 * np.asarray(res.solve_time)).tolist(),
        "failures": m["solver_failures"],
        "twr50": m["twr50"],
        "d_f_km": m["d_f_km"],
        "j_cl": m["j_cl"],
        "n": int(res.plans[0].size),
        "stats": {k: v for k, v in getattr(planner, "stats", {}).items() if k != "iterations"},
    }
    its = getattr(planner, "stats", {}).get("iterations")
    if its:
        out["iterations_mean"] = float(np.mean(its))
    if prof:
        out["profile"] = prof
    return out


# ----------------------------------------------------------------- J_cl reference
def _reference_path(data_key: str, scenario, seed: int, horizon_h: float) -> Path:
    from omegaconf import OmegaConf

    sc = OmegaConf.to_container(OmegaConf.load(ROOT / "romexp" / "conf" / "scenario" / "station_keeping.yaml"))
    sc.pop("defaults", None)  # the default actuator (symmetric u_max_mps) is the one before it existed
    sqp = OmegaConf.to_container(OmegaConf.load(ROOT / "romexp" / "conf" / "planner" / "sqp.yaml"))
    rom = OmegaConf.to_container(OmegaConf.load(ROOT / "romexp" / "conf" / "flow_model" / "pod_galerkin.yaml"))
    ekf = OmegaConf.to_container(OmegaConf.load(ROOT / "romexp" / "conf" / "estimator" / "ekf.yaml"))
    sqp.update(REFERENCE)
    for k in ("n_screen", "warm_max_iter", "multistart_every"):  # do not change a converged every-plan solve
        sqp.pop(k, None)
    blob = json.dumps([data_key, sc, sqp, rom, ekf, seed, float(horizon_h)], sort_keys=True, default=str)
    key = hashlib.sha256(blob.encode()).hexdigest()[:16]
    cache = Path(os.environ.get("ROMEXP_CACHE_DIR", ROOT / "outputs" / "cache"))
    return cache / f"bench_reference_{key}.json"


def reference(mode: str, horizon_h: float, data, model, scenario, seed: int, data_key: str) -> dict | None:
    """The J_cl reference of a horizon: cached, computed (``mode="run"``) or None."""
    path = _reference_path(data_key, scenario, seed, horizon_h)
    if path.exists():
        return json.loads(path.read_text())
    if mode != "run":
        return None
    print(f"  computing the J_cl reference at {horizon_h:g} h (sqp-ref, slow) ...", file=sys.stderr, flush=True)
    r = closed_loop("sqp-ref", horizon_h, data, model, scenario, seed)
    rec = {k: r[k] for k in ("loop_s", "setup_s", "cpu_s", "failures", "twr50", "d_f_km", "j_cl", "n")}
    rec.update(
        {
            "horizon_h": horizon_h,
            "reference": REFERENCE,
            "seed": seed,
            "stats": r["stats"],
            "solve_p50_ms": float(np.percentile(r["solve_ms"], 50)),
            "uptime": _uptime(),
        }
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec, indent=1, default=str))
    return rec


# ----------------------------------------------------------------- output
def _uptime() -> str:
    try:
        with open("/proc/loadavg") as f:
            a = f.read().split()[:3]
        return f"load average {a[0]}, {a[1]}, {a[2]} on {os.cpu_count()} cores"
    except OSError:
        return f"{os.cpu_count()} cores"


def print_table(rows: list[dict], refs: dict, repeats: int) -> None:
    head = (
        f"{'planner':8s} {'H h':>4s} {'N':>3s} {'loop s':>7s} {'setup s':>7s} {'cpu s':>6s} {'p50 ms':>7s} "
        f"{'p95 ms':>7s} {'max ms':>7s} {'fail':>4s} {'TWR50':>6s} {'d_f km':>6s} {'J_cl':>6s} {'J/Jref':>6s} "
        f"{'paper s':>7s} {'paper/ours':>10s}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        st = np.asarray(r["solve_ms"], float)
        ref = refs.get(r["horizon_h"])
        ratio_j = f"{r['j_cl'] / ref['j_cl']:6.3f}" if ref else f"{'-':>6s}"
        paper = PAPER_RT_S.get(r["horizon_h"])
        ps = f"{paper:7.0f}" if paper else f"{'-':>7s}"
        pr = f"{paper / r['loop_s']:9.0f}x" if paper else f"{'-':>10s}"
        print(
            f"{r['planner']:8s} {r['horizon_h']:4g} {r['n']:3d} {r['loop_s']:7.3f} {r['setup_s']:7.3f} "
            f"{r['cpu_s']:6.2f} {np.percentile(st, 50):7.2f} {np.percentile(st, 95):7.2f} {st.max():7.1f} "
            f"{r['failures']:4d} {r['twr50']:6.3f} {r['d_f_km']:6.1f} {r['j_cl']:6.3f} {ratio_j} {ps} {pr}"
        )
    same = all(len(set(np.round(r.get("spread", [r["j_cl"]]), 12))) == 1 for r in rows)
    print(
        f"(medians of {repeats} run(s) per row; metrics {'identical' if same else 'NOT identical'} across the "
        "repeats; p50/p95/max pooled over the runs; J_ref: "
        + (
            ", ".join(f"{h:g} h {v['j_cl']:.3f}" for h, v in sorted(refs.items()) if v)
            or "not computed, use --reference run"
        )
        + ")"
    )
    by = {}
    for r in rows:
        by.setdefault(r["planner"], {})[r["horizon_h"]] = r["loop_s"]
    for name, d in by.items():
        hs = sorted(d)
        if len(hs) >= 2 and d[hs[0]] > 0:
            paper = (
                f"; paper {PAPER_RT_S[hs[-1]] / PAPER_RT_S[hs[0]]:.1f}x"
                if hs[0] in PAPER_RT_S and hs[-1] in PAPER_RT_S
                else ""
            )
            print(
                f"growth {name}: {d[hs[-1]] / d[hs[0]]:.1f}x loop time for {hs[-1] / hs[0]:g}x the horizon "
                f"({hs[0]:g} -> {hs[-1]:g} h){paper}"
            )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeats", type=int, default=3, help="runs per row (medians are reported)")
    ap.add_argument("--horizons", type=float, nargs="+", default=[1.5, 3.0, 6.0, 12.0], help="planner horizons (h)")
    ap.add_argument("--planners", nargs="+", default=["rti", "sqp"], help=f"of {sorted(PLANNERS)} and --variant names")
    ap.add_argument("--seed", type=int, default=0, help="sensor-noise seed, the same for every row")
    ap.add_argument("--quick", action="store_true", help="1 repeat, horizons 1.5 and 12 h, no paper-sized build")
    ap.add_argument(
        "--reference",
        choices=["cached", "run", "off"],
        default="cached",
        help="J_cl reference: use the cached one, compute missing ones (slow), or none",
    )
    ap.add_argument("--regenerate-data", action="store_true", help="also time a fresh data generation (temp dir)")
    ap.add_argument("--no-paper-data", action="store_true", help="skip the paper-sized ERA5-format build times")
    ap.add_argument("--profile", metavar="PLANNER:H", help="cProfile one closed loop instead of the table")
    ap.add_argument("--breakdown", type=int, metavar="N", help="time the pieces of one SQP iteration at horizon N")
    ap.add_argument(
        "--study",
        action="store_true",
        help="J_cl study instead of the table: every planner once per seed of --seeds, against the reference",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4], help="seeds of --study")
    ap.add_argument("--dp", action="store_true", help="only time single DP plans at 6 h (dp, dp_forward)")
    ap.add_argument("--overhead", action="store_true", help="only the per-job overhead rows (benchmarks/overhead.py)")
    ap.add_argument("--no-overhead", action="store_true", help="skip the per-job overhead rows")
    ap.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME:GROUP:k=v,...",
        help="an extra planner, e.g. sqp-w4:sqp:n_starts=0,warm_max_iter=4 (values are Python literals)",
    )
    a = ap.parse_args(argv)
    for spec in a.variant:
        vname, group, kv = (spec.split(":", 2) + [""])[:3]
        PLANNERS[vname] = (group, {k: _literal(v) for k, v in (item.split("=", 1) for item in kv.split(",") if item)})
    bad = [p for p in a.planners if p not in PLANNERS]
    if bad:
        ap.error(f"unknown planner(s) {bad}; known: {sorted(PLANNERS)}")
    if a.quick:
        a.repeats, a.horizons, a.no_paper_data = 1, [1.5, 12.0], True

    print(f"romexp benchmark, {time.strftime('%Y-%m-%d %H:%M')}, {_uptime()}", flush=True)
    if a.overhead:
        from overhead import measure, print_overhead  # benchmarks/overhead.py

        print_overhead(measure(a.repeats))
        return
    data, dinfo = load_default_data(a.regenerate_data)
    scenario = _conf("scenario", "station_keeping")
    build = build_times(data, 1 if a.quick else a.repeats)
    model = build.pop("model")
    if a.profile:
        name, h = a.profile.split(":")
        r = closed_loop(name, float(h), data, model, scenario, a.seed, profile=True)
        print(f"{name} {h} h: loop {r['loop_s']:.3f} s (profiled), setup {r['setup_s']:.3f} s")
        s = io.StringIO()
        pstats.Stats(r["profile"], stream=s).sort_stats("tottime").print_stats(25)
        print(s.getvalue())
        return
    if a.dp:
        print_dp_timing(dp_timing(model, scenario))
        print_dp_timing(dp_timing(model, scenario, group="dp_forward"))
        return
    if a.breakdown:
        breakdown(model, scenario, a.breakdown)
        return
    if a.study:
        study(a, data, model, scenario, dinfo["cache_key"])
        return
    comp = component_times(data, model, scenario)

    rows = []
    for h in a.horizons:
        for name in a.planners:
            runs = [closed_loop(name, h, data, model, scenario, a.seed) for _ in range(max(a.repeats, 1))]
            row = {"planner": name, "horizon_h": h, "n": runs[0]["n"]}
            for k in ("loop_s", "setup_s", "cpu_s"):
                row[k] = _median([r[k] for r in runs])
            row["solve_ms"] = [t for r in runs for t in r["solve_ms"]]
            for k in ("failures", "twr50", "d_f_km", "j_cl"):  # deterministic for a seed; the first run's
                row[k] = runs[0][k]
            row["spread"] = [r["j_cl"] for r in runs]
            rows.append(row)
            print(f"  {name} {h:g} h: loop {row['loop_s']:.3f} s", file=sys.stderr, flush=True)
    refs = {}
    if a.reference != "off":
        for h in a.horizons:
            refs[h] = reference(a.reference, h, data, model, scenario, a.seed, dinfo["cache_key"])
    refs = {h: v for h, v in refs.items() if v}
    paper = None if a.no_paper_data else paper_sized_build(1 if a.quick else a.repeats)

    print()
    print_table(rows, refs, a.repeats)
    print()
    g = f"{build['snapshots']} snapshots of {build['shape']}"
    print("build (wall, median):")
    if "generate_s" in dinfo:
        print(f"  data generation           {dinfo['generate_s']:8.2f} s   (NavierStokesSource, fresh)")
    print(f"  data load (cached)        {dinfo['load_s']:8.3f} s")
    print(f"  POD                       {build['pod_s']:8.3f} s   ({g})")
    print(f"  Galerkin operators        {build['galerkin_s']:8.3f} s   (r = {model.basis_.n_modes})")
    print(f"  ROM fit (POD + Galerkin)  {build['fit_s']:8.3f} s")
    if paper:
        pg = f"{paper['snapshots']} snapshots of {paper['shape']}"
        print(
            f"  paper-sized ERA5-format: load {paper['load_s']:.2f} s, POD {paper['pod_s']:.3f} s, "
            f"Galerkin {paper['galerkin_s']:.3f} s, fit {paper['fit_s']:.3f} s   ({pg})"
        )
    print(f"  EKF step                  {comp['ekf_step_ms']:8.3f} ms")
    print(f"  ROM forecast, {comp['forecast_n']} steps    {comp['forecast_ms']:8.3f} ms")
    wind = f"  wind v, J, H at {comp['forecast_n']} stages {comp['wind_derivs_ms']:8.3f} ms"
    print(f"{wind}   (WindInterpolant.derivatives)")
    print_dp_timing(dp_timing(model, scenario))
    print_dp_timing(dp_timing(model, scenario, group="dp_forward"))
    if not a.no_overhead:
        from overhead import measure, print_overhead  # benchmarks/overhead.py: fresh romexp processes

        print_overhead(measure(1 if a.quick else a.repeats))
    print(f"({_uptime()} at the end)")


def _literal(v: str):
    import ast

    try:
        return ast.literal_eval(v)
    except (ValueError, SyntaxError):
        return v


def study(a, data, model, scenario, data_key: str) -> None:
    """J_cl of every planner over several seeds against the reference (mean and per seed)."""
    print(f"J_cl study: seeds {a.seeds}, horizons {a.horizons}; J_ref = sqp-ref {REFERENCE}")
    for h in a.horizons:
        refs = {sd: reference(a.reference, h, data, model, scenario, sd, data_key) for sd in a.seeds}
        print(
            f"\n{h:g} h   "
            + "  ".join(
                f"seed {sd}: J_ref {r['j_cl']:.3f} d_f {r['d_f_km']:.0f} ({r['loop_s']:.0f} s)"
                if r
                else f"seed {sd}: -"
                for sd, r in refs.items()
            )
        )
        head = (
            f"{'planner':16s} {'loop s':>7s} {'cpu s':>6s} {'J_cl mean':>9s} {'J/Jref':>7s} {'ratio/seed':>32s} "
            f"{'d_f km':>7s} {'TWR50':>6s} {'fail':>4s} {'its':>5s}"
        )
        print(head)
        for name in a.planners:
            rs = [closed_loop(name, h, data, model, scenario, sd) for sd in a.seeds]
            j = np.array([r["j_cl"] for r in rs])
            jr = np.array([refs[sd]["j_cl"] if refs[sd] else np.nan for sd in a.seeds])
            per = " ".join(f"{x:.2f}" for x in j / jr)
            print(
                f"{name:16s} {_median([r['loop_s'] for r in rs]):7.3f} {_median([r['cpu_s'] for r in rs]):6.2f} "
                f"{j.mean():9.4f} {j.mean() / jr.mean():7.3f} {per:>32s} "
                f"{np.mean([r['d_f_km'] for r in rs]):7.1f} {np.mean([r['twr50'] for r in rs]):6.3f} "
                f"{sum(r['failures'] for r in rs):4d} {np.mean([r.get('iterations_mean', np.nan) for r in rs]):5.2f}",
                flush=True,
            )
    print(f"({_uptime()})")


def breakdown(model, scenario, N: int, reps: int = 50) -> None:
    """CPU time (ms) of the pieces of one SQP iteration at horizon N on the default basis."""
    from romexp.planners import SQPPlanner
    from romexp.planners.qp import resolve_qp
    from romexp.sim.step import planning_context
    from romexp.threads import single_thread_blas

    p = SQPPlanner(horizon_h=N * scenario.dt / 3600.0, n_starts=0)
    p.setup(planning_context(model, scenario, N))
    P = p.problem_
    rng = np.random.default_rng(0)
    A = np.ascontiguousarray(model.forecast(rng.standard_normal(model.basis_.n_modes) * 3, scenario.dt, N)[:N].T)
    x0n = np.array([-1.5, 1.0, 0.5])
    u = np.clip(np.sin(np.arange(N) / 5) * 1.5, -1, 1)
    X, _ = P.rollout(x0n, u, A)
    g, H = P.gradient_hessian(X, u, A, "exact")
    lb, ub = P.zbounds(0.5)
    zc = 0.5 + p.c * np.cumsum(u)
    qp = (H, g, -1 - u, 1 - u, lb - zc, ub - zc)

    def tm(f):
        f()
        c0 = time.process_time()
        for _ in range(reps):
            f()
        return (time.process_time() - c0) / reps * 1e3

    def solver(name):
        s = resolve_qp(name)
        s.setup(N, p.c)
        return s

    with single_thread_blas():
        t = {
            "rollout": tm(lambda: P.rollout(x0n, u, A)),
            "derivs_gn": tm(lambda: P.stage_derivatives(X, A, 1)),
            "derivs_exact": tm(lambda: P.stage_derivatives(X, A, 2)),
            "qp_data_gn": tm(lambda: P.gradient_hessian(X, u, A, "gauss-newton")),
            "qp_data_exact": tm(lambda: P.gradient_hessian(X, u, A, "exact")),
            "eigh": tm(lambda: np.linalg.eigh(H)),
        }
        for name in ("ipm", "daqp"):
            s = solver(name)
            t[f"qp {name}"] = tm(lambda s=s: s.solve(*qp))
        make = tm(lambda: solver("qpoases"))
        t["qp qpoases (cold)"] = tm(lambda: solver("qpoases").solve(*qp)) - make
    print(f"N={N}: " + ", ".join(f"{k} {v:.3f}" for k, v in t.items()) + "  (ms CPU per call)")


if __name__ == "__main__":
    with contextlib.suppress(KeyboardInterrupt):
        main()
