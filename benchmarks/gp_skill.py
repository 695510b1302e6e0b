"""How much of the forecast's error a GP of the balloon's own measurements predicts, by lead time.

A study for the BLE navigator's correction (``romexp.estimators.error_gp``), on the strato
episodes (BLE's forecast and true wind of seeds 1000-1019). On each episode a balloon drifts
with the TRUE wind for 48 h while its pressure wanders between levels (holds of 1-4 h, moves at
2 Pa/s), measuring the wind every 3 min. Every 30 min from 6 h on, the GP is fitted on the
measurements of its window and predicts the forecast's error at the balloon's future horizontal
positions 0.5-6 h ahead, at 11 pressures across the band (the DP's choices, not only the level
flown). Printed: the corrected forecast's RMSE against the truth as a fraction of the raw
forecast's (1.0 = no skill), per lead, mean ± SEM over episodes; lower is better.

    .venv/bin/python benchmarks/gp_skill.py [--episodes 0-19] [--data DIR]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import Matern

from romexp.ble.runner import parse_seeds
from romexp.estimators.error_gp import ErrorGP
from romexp.sim import pressure_balloon as pb

REPO = Path(__file__).resolve().parents[1]
LEADS_H = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0)
LEVELS = np.linspace(6000.0, 11000.0, 11)


class BLEWindGP:
    """BLE 1.0.1's WindGP model (env/wind_gp.py): Matern nu=1/2, scales 357 km, 326 Pa, 34560 s,
    signal 3.6^2, alpha 0.05; scikit-learn, as BLE fits it (the reference of the kernel's shape)."""

    def __init__(self, window_h=12.0, max_points=160):
        k = 3.6**2 * Matern(length_scale=[357e3, 357e3, 326.0, 34560.0], length_scale_bounds="fixed", nu=0.5)
        self.gp = GaussianProcessRegressor(kernel=k, alpha=0.05, optimizer=None)
        self.window, self.max_points = window_h * 3600.0, max_points
        self.X, self.E = [], []

    def reset(self):
        self.X, self.E = [], []
        return self

    def add(self, x, y, p, t, eu, ev):
        self.X.append((x, y, p, t))
        self.E.append((eu, ev))

    def predict(self, Q):
        X, E = np.array(self.X), np.array(self.E)
        keep = np.flatnonzero(X[:, 3] >= X[-1, 3] - self.window)[-self.max_points :]
        self.gp.fit(X[keep], E[keep])
        return self.gp.predict(Q)


class Ours:
    def __init__(self, **kw):
        self.gp = ErrorGP(**kw)

    def reset(self):
        self.gp.reset()
        return self

    def add(self, *a):
        self.gp.add(*a)

    def predict(self, Q):
        return self.gp.mean_points(Q[:, 0], Q[:, 1], Q[:, 2], Q[:, 3])


VARIANTS = {
    "preset (SE 300 km, 400 Pa, 6 h, s/n 10)": lambda: Ours(),
    "SE at BLE's WindGP scales (357 km, 326 Pa, 9.6 h, s 3.6, n 0.22)": lambda: Ours(
        length_scale_km=357.0, length_scale_pa=326.0, time_scale_h=9.6, signal_std_mps=3.6, noise_std_mps=0.05**0.5
    ),
    "BLE's WindGP (Matern 1/2, scikit-learn)": lambda: BLEWindGP(),
}


def trajectory(ep: dict, rng: np.random.Generator, step_s=180.0, hours=48.0):
    """(n, 4) x, y, p, t of a balloon drifting with the truth; its (n, 2) measured errors."""
    truth, fc = pb.FieldReader(ep["truth"]), pb.FieldReader(ep["forecast"])
    r, a = 200e3 * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
    x, y, p = r * np.cos(a), r * np.sin(a), rng.uniform(6000.0, 11000.0)
    target, hold_until = p, rng.uniform(1, 4) * 3600.0
    pts, errs = [], []
    for k in range(int(hours * 3600 / step_s)):
        t = k * step_s
        w = truth(x, y, p, t)
        pts.append((x, y, p, t))
        errs.append(w - fc(x, y, p, t))
        if t >= hold_until:
            target, hold_until = rng.uniform(6000.0, 11000.0), t + rng.uniform(1, 4) * 3600.0
        p += float(np.clip(target - p, -2.0 * step_s, 2.0 * step_s))
        x, y = x + w[0] * step_s, y + w[1] * step_s
    return np.array(pts), np.array(errs), truth, fc


def episode_scores(ep, rng, models):
    X, E, truth, fc = trajectory(ep, rng)
    sse = {name: np.zeros(len(LEADS_H)) for name in ["raw", *models]}
    for m in models.values():
        m.reset()
    n_step = {h: int(round(h * 3600 / 180.0)) for h in LEADS_H}
    for j in range(X.shape[0]):
        for m in models.values():
            m.add(*X[j], *E[j])
        t0 = X[j, 3]
        if t0 < 6 * 3600 or j % 10 or j + n_step[LEADS_H[-1]] >= X.shape[0]:
            continue
        Q, truth_err = [], []
        for h in LEADS_H:
            xf, yf, _, tf = X[j + n_step[h]]
            for p in LEVELS:
                Q.append((xf, yf, p, tf))
                truth_err.append(truth(xf, yf, p, tf) - fc(xf, yf, p, tf))
        Q, truth_err = np.array(Q), np.array(truth_err).reshape(len(LEADS_H), LEVELS.size, 2)
        sse["raw"] += np.sum(truth_err**2, axis=(1, 2))
        for name, m in models.items():
            pred = np.asarray(m.predict(Q)).reshape(len(LEADS_H), LEVELS.size, 2)
            sse[name] += np.sum((truth_err - pred) ** 2, axis=(1, 2))
    return {name: np.sqrt(sse[name] / sse["raw"]) for name in models}, np.sqrt(sse["raw"] / (E.shape[0] / 10))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", default="0-19")
    ap.add_argument("--data", default=os.environ.get("ROMEXP_STRATO_DIR", str(REPO.parent / "shared/data/strato")))
    a = ap.parse_args(argv)
    rows: dict[str, list] = {name: [] for name in VARIANTS}
    for k in parse_seeds(a.episodes):
        ep = pb.strato_episode(a.data, k)
        scores, _ = episode_scores(ep, np.random.default_rng(1000 + k), {n: f() for n, f in VARIANTS.items()})
        for name, s in scores.items():
            rows[name].append(s)
        print(f"episode {k}: " + "  ".join(f"{np.mean(s):.3f}" for s in scores.values()), flush=True)
    print("\ncorrected RMSE / raw RMSE by lead (h), mean ± SEM over episodes; lower is better")
    print(f"{'model':70s}" + "".join(f"{h:>14g}" for h in LEADS_H))
    for name, r in rows.items():
        r = np.array(r)
        m, se = r.mean(axis=0), r.std(axis=0, ddof=1) / np.sqrt(r.shape[0]) if r.shape[0] > 1 else 0 * r[0]
        print(f"{name:70s}" + "".join(f"{mi:>8.3f}±{si:.3f}" for mi, si in zip(m, se, strict=True)))


if __name__ == "__main__":
    main()
