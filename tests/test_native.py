"""romexp._native: the optional compiled kernels build, load, and fail softly."""

from __future__ import annotations

import importlib

import numpy as np


def test_builds_into_the_cache_dir_and_falls_back_without_a_compiler(tmp_path, monkeypatch):
    import romexp._native as native

    monkeypatch.setenv("ROMEXP_NATIVE_DIR", str(tmp_path / "ok"))
    mod = importlib.reload(native)
    try:
        so = mod.lib()
        if so is not None:  # a C compiler is available: built once, then loaded from the cache
            assert len(list((tmp_path / "ok").glob("libromexp_*.so"))) == 1
            out, work = np.empty((2, 1)), mod.forecast_workspace(1)
            arrs = (np.ones(1), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1), out, work)
            so.quad_forecast(1, 2, 1, 1.0, *(mod.ptr(x) for x in arrs))
            np.testing.assert_allclose(out.ravel(), [1.0, 2.0])  # da/dt = 1
        monkeypatch.setenv("ROMEXP_NATIVE_DIR", str(tmp_path / "none"))
        monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
        mod = importlib.reload(native)
        assert mod.lib() is None  # a warning, no exception
        monkeypatch.setenv("ROMEXP_NATIVE", "0")
        mod = importlib.reload(native)
        assert mod.lib() is None
    finally:
        monkeypatch.undo()
        importlib.reload(native)
