"""romexp.threads: the BLAS limiter and the stdout silencer; the simulator imports no CasADi."""

import os
import subprocess
import sys

import pytest

from romexp.threads import blas_depth, quiet_stdout, single_thread_blas


@pytest.mark.cli
def test_importing_the_simulator_does_not_load_casadi_or_the_planners():
    code = (
        "import sys, romexp.sim.loop; "
        "bad = [m for m in sys.modules if m == 'casadi' or m.startswith('romexp.planners')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


def test_blas_limit_is_reentrant_and_limits_to_one_thread():
    from threadpoolctl import threadpool_info

    assert blas_depth() == 0
    with single_thread_blas():
        with single_thread_blas():
            assert blas_depth() == 2
            assert all(p["num_threads"] == 1 for p in threadpool_info() if p["user_api"] == "blas")
        assert blas_depth() == 1
    assert blas_depth() == 0


def test_quiet_stdout_silences_c_and_python_writes(capfd):
    with quiet_stdout():
        print("python-level")
        os.write(1, b"fd-level\n")
    print("after")
    out = capfd.readouterr().out
    assert "python-level" not in out and "fd-level" not in out and "after" in out
