"""How much can knowing the forecast error now change the choice of layer? An open-loop check on strato.

For each test episode, every 3 h (t0 = 0, 3, ..., 39 h) and at the station and 50 km N, S, E, W of it,
each level's mean wind over the next H = 6 h is predicted four ways:

- ``forecast``: the forecast alone;
- ``nowcast, all levels``: forecast + rho * e(t0), e the true error at t0 on every level (what a
  full sounding of the column would give), rho the mean lag correlation of the error over 0..H-1 h,
  measured on the training episodes 0-9;
- ``nowcast, a random level``: the same correction on one random level, the forecast elsewhere
  (a balloon measures the layer it is in);
- ``nowcast, the chosen level``: the correction on the level the forecast says is slowest, the
  forecast elsewhere (the balloon sits in the layer it chose and measures it).

Scored against the truth's H-h mean: the vector error, and the regret of riding the layer that
prediction calls slowest, |V_true(chosen)| - min |V_true| (m/s; times H, km of extra drift), with the
fraction of optimal choices. Mean +- SEM over the episodes. No navigation is run; it bounds what an
estimator can give a station-keeping planner on this data.

    ROMEXP_STRATO_DIR=/work/strato_more python benchmarks/layer_value.py --episodes 10-59
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
POINTS = ((10, 10), (9, 10), (11, 10), (10, 9), (10, 11))  # (lat index, lon index): station, 50 km N, S, W, E
WAYS = ("forecast", "nowcast, all levels", "nowcast, a random level", "nowcast, the chosen level")


def load(truth_file: Path) -> tuple[np.ndarray, np.ndarray]:
    """(forecast, truth) wind, (time, level, lat, lon, 2) m/s."""
    import xarray as xr

    with xr.open_dataset(truth_file) as t, xr.open_dataset(truth_file.with_name("forecast" + truth_file.name[5:])) as f:
        return (
            np.stack([f.u.values, f.v.values], -1).astype(float),
            np.stack([t.u.values, t.v.values], -1).astype(float),
        )


def lag_corr(errors: list[np.ndarray], lags: int) -> np.ndarray:
    """Correlation of the error with itself l hours later, l = 0..lags-1, pooled over episodes."""
    out = []
    for lag in range(lags):
        out.append(np.mean([np.corrcoef(e[: e.shape[0] - lag].ravel(), e[lag:].ravel())[0, 1] for e in errors]))
    return np.array(out)


def episode_scores(F: np.ndarray, T: np.ndarray, rho_mean: float, horizon: int, rng) -> dict[str, np.ndarray]:
    """Per way: (error, regret, optimal) averaged over the episode's start times and points."""
    acc: dict[str, list] = {w: [] for w in WAYS}
    for t0 in range(0, F.shape[0] - horizon, 3):
        for i, j in POINTS:
            vt, vf = T[t0 : t0 + horizon, :, i, j].mean(0), F[t0 : t0 + horizon, :, i, j].mean(0)
            vn = vf + rho_mean * (T[t0, :, i, j] - F[t0, :, i, j])
            rand, chosen = vf.copy(), vf.copy()
            k = rng.integers(vf.shape[0])
            rand[k] = vn[k]
            k = int(np.argmin(np.hypot(*vf.T)))
            chosen[k] = vn[k]
            speed = np.hypot(*vt.T)
            for w, v in zip(WAYS, (vf, vn, rand, chosen)):
                regret = speed[int(np.argmin(np.hypot(*v.T)))] - speed.min()
                acc[w].append((np.sqrt(((v - vt) ** 2).sum(-1).mean()), regret, regret < 1e-12))
    return {w: np.mean(np.array(a, float), axis=0) for w, a in acc.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", default="10-19", help="test episodes (indices in date order), e.g. 10-59")
    ap.add_argument("--horizon-h", type=int, default=6)
    a = ap.parse_args(argv)
    folder = Path(os.environ.get("ROMEXP_STRATO_DIR", ROOT / ".." / "shared" / "data" / "strato"))
    files = sorted(folder.glob("truth_*.nc"))
    from navigation import parse_episodes

    test = parse_episodes(a.episodes)
    if max(test) >= len(files):
        raise SystemExit(f"--episodes {a.episodes}: {folder} has episodes 0-{len(files) - 1}; test on 10 and above")
    errors = [t - f for f, t in (load(p) for p in files[:10])]
    rho = lag_corr(errors, a.horizon_h)
    rng = np.random.default_rng(0)
    per = [episode_scores(*load(files[k]), float(rho.mean()), a.horizon_h, rng) for k in test]
    print(f"error lag correlation (training 0-9), 0..{a.horizon_h - 1} h: {np.round(rho, 3).tolist()}")
    print(f"\n{len(per)} test episodes ({a.episodes}), {a.horizon_h}-h mean wind per level; mean ± SEM over episodes\n")
    print("| prediction | vector error (m/s) | slowest-layer regret (m/s) | optimal choice |")
    print("|---|---|---|---|")
    for w in WAYS:
        x = np.array([p[w] for p in per])
        m, s = x.mean(0), x.std(0, ddof=1) / np.sqrt(len(x))
        print(f"| {w} | {m[0]:.3f} ± {s[0]:.3f} | {m[1]:.3f} ± {s[1]:.3f} | {m[2]:.2f} ± {s[2]:.2f} |")
    print("\n| paired regret difference | mean ± SEM (m/s) |\n|---|---|")
    for w in WAYS[1:]:
        d = np.array([p[w][1] - p["forecast"][1] for p in per])
        print(f"| {w} - forecast | {d.mean():+.3f} ± {d.std(ddof=1) / np.sqrt(d.size):.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
