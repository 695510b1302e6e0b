"""Time derivatives of coefficient trajectories, never across segment boundaries.

The data-driven flow models (``romexp.rom.opinf``, ``romexp.rom.calibrated``) regress
da/dt on a. A dataset is made of contiguous segments (``romexp.data.contract.segments``);
a finite difference across a gap or across the start of an independent run would mix
unrelated states, so every segment is differentiated on its own:

- interior samples: the second-order central difference of ``numpy.gradient`` (on a
  non-uniform time axis its three-point form, exact for quadratics in t);
- the first and last sample of a segment: the second-order one-sided three-point formula
  (``edge_order=2``), also exact for quadratics;
- segments of fewer than ``min_samples`` (default 3) samples give no derivative and are
  skipped.

The truncation error is O(dt^2 * d3a/dt3) inside a segment (a factor ~2 larger at the two
ends), so the sampling step has to resolve the fastest modes kept.

Pure numerics: arrays in, arrays out (a in m/s, t in s, da/dt in m s-2).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _check_slices(segments: Sequence[slice] | None, n: int) -> list[slice]:
    if segments is None:
        return [slice(0, n)]
    out = []
    for s in segments:
        if not isinstance(s, slice) or s.step not in (None, 1):
            raise ValueError(f"segments must be contiguous index slices (step 1); got {s!r}")
        start, stop, _ = s.indices(n)
        if (s.start is not None and s.start > n) or (s.stop is not None and s.stop > n):
            raise ValueError(f"segment {s!r} reaches beyond the {n} samples")
        out.append(slice(start, max(start, stop)))
    return out


def time_derivatives(
    a: np.ndarray,
    t: np.ndarray,
    segments: Sequence[slice] | None = None,
    min_samples: int = 3,
    return_index: bool = False,
):
    """(a_samples, da_dt_samples) of trajectories ``a`` (n, r) at times ``t`` (n,), per segment.

    ``segments`` are index slices along the first axis (e.g. ``contract.segments(ds)``;
    None = one segment). Segments of fewer than ``min_samples`` samples (>= 3) are skipped;
    the results of the others are stacked in order: two arrays of shape (m, r), m the number
    of samples of the kept segments. With ``return_index`` the indices (m,) of the samples
    in ``a`` are returned as a third item.
    """
    a = np.asarray(a, dtype=float)
    t = np.asarray(t, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"a has shape {a.shape}; expected (n_times, r)")
    if t.shape != (a.shape[0],):
        raise ValueError(f"t has shape {t.shape}; expected ({a.shape[0]},), one time per row of a")
    if int(min_samples) < 3:
        raise ValueError(
            f"min_samples={min_samples} must be >= 3 (second-order one-sided "
            "differences at the segment ends need 3 samples)"
        )
    r = a.shape[1]
    xs, ds, idx = [], [], []
    for s in _check_slices(segments, a.shape[0]):
        ts, as_ = t[s], a[s]
        if ts.size < min_samples:
            continue
        if not np.all(np.isfinite(ts)) or not np.all(np.diff(ts) > 0):
            raise ValueError(f"times of segment {s.start}:{s.stop} are not finite and strictly increasing")
        xs.append(as_)
        ds.append(np.gradient(as_, ts, axis=0, edge_order=2))
        idx.append(np.arange(s.start, s.stop))
    if xs:
        out = (np.concatenate(xs), np.concatenate(ds))
        index = np.concatenate(idx)
    else:
        out = (np.empty((0, r)), np.empty((0, r)))
        index = np.empty(0, dtype=int)
    return (*out, index) if return_index else out
