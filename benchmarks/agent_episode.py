"""Time romexp.agent.Navigator.act over one 48-h strato episode at 3-min steps (960 calls).

    .venv/bin/python benchmarks/agent_episode.py [--planner dp_forward] [--dt-min 3] [--episode 10]

The navigator comes from romexp's configs (forecast_pod_stationary + EKF on the error modes, the strato
balloon's rate table), is fitted on the first 10 episodes, and is reset with the test
episode's forecast FILE opened as it is (ERA5 layout); an external loop advects the point in
the episode's truth (explicit Euler on the truth, sensor noise 0.5 m/s) and calls act. Prints
ms/act p50/p95 (whole act, and act minus the planner's solve: the navigator's own overhead),
the episode's planning time and TWR50.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import xarray as xr

from romexp.agent import Navigator
from romexp.sim.truth import TrueWind

STRATO = Path(os.environ.get("ROMEXP_STRATO_DIR", "/work/shared/data/strato"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--planner", default="dp_forward")
    ap.add_argument("--dt-min", type=float, default=3.0)
    ap.add_argument("--episode", type=int, default=10)
    ap.add_argument("--hours", type=float, default=48.0)
    a = ap.parse_args()
    nav = Navigator.from_config(
        [
            f"data.dir={STRATO}",
            "data=strato",
            f"data.test_episode={a.episode}",
            "flow_model=forecast_pod_stationary",
            "estimator=ekf",
            f"planner={a.planner}",
            "scenario/actuator=rate_table",
            "scenario.alt_min_km=15",
            "scenario.alt_max_km=19.5",
            "scenario.start_alt_km=17",
            "scenario.duration_h=47",
            f"scenario.dt_min={a.dt_min}",
        ]
    )
    data = nav.source.load()
    t = time.perf_counter()
    nav.fit(data.train)
    fit_s = time.perf_counter() - t
    date = data.test.attrs["dates"].replace("-", "")
    forecast = xr.open_dataset(STRATO / f"forecast_{date}.nc")  # the ERA5-layout file as it is
    t = time.perf_counter()
    nav.reset(forecast, station=(0.0, 0.0), alt_limits=(15e3, 19.5e3), t_end=float(data.test["time"][-1]))
    reset_s = time.perf_counter() - t
    truth = TrueWind(data.test, ("u", "v"))
    rng = np.random.default_rng(0)
    dt, n = a.dt_min * 60.0, int(round(a.hours * 60 / a.dt_min))
    p, ms, solve, inside = np.array([-30e3, 20e3, 17e3]), [], [], 0
    for k in range(n):
        w = truth.at(p[None], k * dt)[0]
        tic = time.perf_counter()
        cmd = nav.act(k * dt, p, w + 0.5 * rng.standard_normal(2))
        ms.append((time.perf_counter() - tic) * 1e3)
        solve.append(cmd.solve_time_s * 1e3)
        p = p + dt * np.array([w[0], w[1], cmd.u_mps])
        p[2] = min(max(p[2], 15e3), 19.5e3)
        inside += np.hypot(p[0], p[1]) <= 50e3
    ms, own = np.array(ms), np.array(ms) - np.array(solve)
    print(
        f"planner={a.planner} dt={a.dt_min:g} min N={nav.n_steps} modes={nav.flow_model.basis_.n_modes} "
        f"(+{nav.pbasis_.n_forecast_modes} forecast) fit {fit_s:.1f} s reset {reset_s * 1e3:.0f} ms"
    )
    print(
        f"act ms p50 {np.percentile(ms, 50):.2f} p95 {np.percentile(ms, 95):.2f}; navigator overhead (act - "
        f"planner) p50 {np.percentile(own, 50):.2f} p95 {np.percentile(own, 95):.2f}; episode {n} calls "
        f"{ms.sum() / 1e3:.1f} s; TWR50 {inside / n:.2f}"
    )


if __name__ == "__main__":
    main()
