"""romexp.kernels.info: which path runs (numba or numba's pure-Python mode)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from romexp import kernels
from romexp.kernels import bspline, rk4


def test_info_names_the_path_that_actually_runs():
    info = kernels.info()
    assert info["numba"] == numba.__version__
    compiled = all(
        isinstance(f, numba.core.registry.CPUDispatcher)
        for f in (rk4.quad_forecast, rk4.quad_step_jacobian, rk4.guard, bspline.bspline_wind)
    )
    assert info["kernels"] == ("numba" if compiled else "python")


@pytest.mark.cli
def test_romexp_numba_0_runs_the_python_source_and_says_so():
    code = (
        "import json, numpy as np; from romexp import kernels; from romexp.kernels import rk4;"
        "M = rk4.fused_operator(-np.eye(2) / 600.0, np.zeros((2, 2, 2)));"
        "out, _ = rk4.quad_forecast(np.ones(2), M, np.array([1.0, 2.0]), 3, 10, 60.0, 1e9);"
        "print(json.dumps([kernels.info(), type(rk4.quad_forecast).__name__, out.tolist()]))"
    )
    env = dict(os.environ, ROMEXP_NUMBA="0")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    info, kind, out = json.loads(res.stdout.strip().splitlines()[-1])
    assert info["kernels"] == "python" and "ROMEXP_NUMBA=0" in info["reason"] and kind == "function"
    M = rk4.fused_operator(-np.eye(2) / 600.0, np.zeros((2, 2, 2)))
    want, _ = rk4.quad_forecast(np.ones(2), M, np.array([1.0, 2.0]), 3, 10, 60.0, 1e9)
    np.testing.assert_allclose(out, want, rtol=1e-14)
    # da/dt = 1 - a / 600 s: the deviation from 600 shrinks by RK4's R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24,
    # z = -60 / 600, per substep (10 substeps per step)
    z = -0.1
    R = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    exact = 600.0 + (np.array([1.0, 2.0]) - 600.0) * R ** (10 * np.arange(4)[:, None])
    np.testing.assert_allclose(out, exact, rtol=1e-12)
