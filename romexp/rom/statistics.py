"""Error statistics of a flow model on its training spans: the P0 and Q of the Kalman filters.

Inputs: the training coefficient trajectories A_s (T_s, r), one per contiguous segment and
sampled every ``dt_train`` (s), and the model's discrete map f(a, dt). Pairs never cross a
segment boundary.

- Coefficient covariance (m2 s-2), over the M = sum_s T_s samples about their pooled mean:
      P0 = (1/M) sum_{s,k} (a_sk - abar)(a_sk - abar)^T
  (for POD coefficients abar = 0 and diag P0 are the POD energies).
- Lead-n residuals e_sk = a_{s,k+n} - f^n(a_sk) (n applications of the map over dt_train, both
  samples in segment s), and their second moment about zero (a model bias is error too):
      Q_n = (1/M_n) sum_{s,k} e_sk e_sk^T,   n = 1..n_max,  Q_0 = 0.
- ``residual_cov(dt)``: the residual covariance over a step dt by linear interpolation in the
  lead between the tabulated leads n dt_train,
      Q(dt) = Q_n + (dt/dt_train - n) (Q_{n+1} - Q_n),   n = floor(dt/dt_train),
  so for dt < dt_train it is Q_1 dt/dt_train, the scaling of a residual that accumulates like a
  random walk; beyond the last lead, Q_nmax dt / (n_max dt_train) (the same random-walk growth).
  Convex combinations and positive multiples of covariances are covariances, so Q(dt) is PSD.
For an Ornstein-Uhlenbeck process da = -Theta a dt + B dW with the exact map f(a, h) =
exp(-Theta h) a, P0 -> Sigma (the Lyapunov solution of Theta Sigma + Sigma Theta^T = B B^T)
and Q_n -> Sigma - F^n Sigma F^nT with F = exp(-Theta dt_train) (tests).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

StepMap = Callable[[np.ndarray, float], np.ndarray]


@dataclass(frozen=True, eq=False)
class CoefficientStatistics:
    """P0 (``cov``), the lead-n residual second moments and the sample counts behind them."""

    mean: np.ndarray  # (r,) m/s, pooled mean of the training coefficients
    cov: np.ndarray  # (r, r) m2 s-2, P0
    dt_train: float  # s, the training sampling step
    residual_covs: np.ndarray  # (n_max + 1, r, r) m2 s-2, Q_n at lead n dt_train; [0] = 0
    n_samples: int  # M
    n_pairs: np.ndarray  # (n_max + 1,) M_n ([0] = M)

    def residual_cov(self, dt: float) -> np.ndarray:
        """Q(dt) (r, r) m2 s-2 over a step dt (s) > 0 (module docstring: interpolation in the lead)."""
        dt = float(dt)
        if not dt > 0 or not np.isfinite(dt):
            raise ValueError(f"residual_cov: dt={dt!r} s must be a positive finite step")
        x = dt / self.dt_train
        n_max = self.residual_covs.shape[0] - 1
        if x >= n_max:
            return self.residual_covs[n_max] * (x / n_max)
        n = int(np.floor(x))
        s = x - n
        return (1.0 - s) * self.residual_covs[n] + s * self.residual_covs[n + 1]


def coefficient_statistics(
    A_segments: Sequence[np.ndarray], step: StepMap, dt_train: float, max_lead_steps: int = 1
) -> CoefficientStatistics:
    """P0 and Q_1..Q_nmax (module docstring) of trajectories ``A_segments`` [(T_s, r), ...].

    ``step(a, dt) -> a_next`` is the model's discrete map; ``dt_train`` (s) the sampling step
    inside every segment; ``max_lead_steps`` = n_max >= 1. Segments shorter than n + 1 samples
    contribute no lead-n pair; a lead with no pair at all is an error.
    """
    if not (isinstance(max_lead_steps, (int, np.integer)) and max_lead_steps >= 1):
        raise ValueError(f"max_lead_steps={max_lead_steps!r}: must be an integer >= 1")
    dt_train = float(dt_train)
    if not dt_train > 0 or not np.isfinite(dt_train):
        raise ValueError(f"dt_train={dt_train!r} s: must be a positive finite sampling step")
    segs = [np.atleast_2d(np.asarray(A, float)) for A in A_segments]
    segs = [A for A in segs if A.shape[0] > 0]
    if not segs:
        raise ValueError("coefficient_statistics: no training sample (empty segment list)")
    r = segs[0].shape[1]
    if any(A.ndim != 2 or A.shape[1] != r for A in segs):
        raise ValueError(f"coefficient_statistics: every segment must be (T_s, r={r}); got {[A.shape for A in segs]}")
    allA = np.concatenate(segs, axis=0)
    if not np.all(np.isfinite(allA)):
        raise ValueError("coefficient_statistics: training coefficients contain NaN or inf")
    mean = allA.mean(axis=0)
    dev = allA - mean
    cov = dev.T @ dev / allA.shape[0]
    Qs = np.zeros((max_lead_steps + 1, r, r))
    counts = np.zeros(max_lead_steps + 1, dtype=int)
    counts[0] = allA.shape[0]
    for A in segs:
        T = A.shape[0]
        pred = A[:-1].copy()  # f^n(a_k), k = 0..T-1-n, advanced lead by lead
        for n in range(1, min(max_lead_steps, T - 1) + 1):
            pred = np.array([step(a, dt_train) for a in pred[: T - n]])
            e = A[n:] - pred
            Qs[n] += e.T @ e
            counts[n] += e.shape[0]
    if np.any(counts[1:] == 0):
        n_bad = int(np.flatnonzero(counts == 0)[0])
        raise ValueError(
            f"coefficient_statistics: no segment has {n_bad + 1} samples for lead {n_bad}; "
            f"lower max_lead_steps (longest segment: {max(A.shape[0] for A in segs)})"
        )
    Qs[1:] /= counts[1:, None, None]
    Qs = 0.5 * (Qs + np.transpose(Qs, (0, 2, 1)))
    return CoefficientStatistics(
        mean=mean,
        cov=0.5 * (cov + cov.T),
        dt_train=dt_train,
        residual_covs=Qs,
        n_samples=int(allA.shape[0]),
        n_pairs=counts,
    )


def uniform_segments(
    coeffs: np.ndarray, times: np.ndarray, segments: Sequence[slice], rtol: float = 0.01
) -> tuple[list[np.ndarray], float]:
    """Split trajectories at segment boundaries and where the step departs from the median
    step inside segments by more than ``rtol``: (pieces [(T_s, r)], dt_train (s))."""
    t = np.asarray(times, float)
    a = np.asarray(coeffs, float)
    steps = np.concatenate([np.diff(t[s]) for s in segments if s.stop - s.start > 1] or [np.zeros(0)])
    if steps.size == 0:
        raise ValueError("training statistics: no segment holds two samples (no step to learn from)")
    dt_train = float(np.median(steps))
    pieces: list[np.ndarray] = []
    for s in segments:
        ts, As = t[s], a[s]
        cut = np.flatnonzero(np.abs(np.diff(ts) - dt_train) > rtol * dt_train) + 1
        edges = [0, *cut.tolist(), ts.size]
        pieces.extend(As[i:j] for i, j in itertools.pairwise(edges) if j > i)
    return pieces, dt_train


def fit_statistics(model, train, max_lead_steps: int = 1) -> CoefficientStatistics | None:
    """Statistics of a fitted model (``basis_``, ``step``) on its training dataset, or None when
    no segment holds a step pair. The model's blow-up counter is left as it was."""
    from romexp.data.contract import segments, stack_velocity

    coeffs = getattr(model, "train_coeffs_", None)
    if coeffs is None:
        coeffs = model.basis_.project(stack_velocity(train, model.basis_.components))
    try:
        pieces, dt_train = uniform_segments(coeffs, np.asarray(train["time"].values, float), segments(train))
    except ValueError:
        return None
    if max(p.shape[0] for p in pieces) < max_lead_steps + 1:
        return None
    blowups = getattr(model, "n_blowups_", None)
    stats = coefficient_statistics(pieces, model.step, dt_train, max_lead_steps)
    if blowups is not None:
        model.n_blowups_ = blowups
    return stats
