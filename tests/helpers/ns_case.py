"""A tiny, short configuration of the built-in Navier-Stokes source (romexp.data.synthetic)."""

from __future__ import annotations

TINY = dict(
    nx=8,
    ny=8,
    nz=8,
    spinup_h=6.0,
    train_days=0.25,
    test_hours=3.0,
    gap_h=2.0,
    snapshot_dt_min=60.0,
    perturbation=0.3,
    progress=False,
)
