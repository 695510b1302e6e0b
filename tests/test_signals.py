"""Ctrl-C and SIGTERM sent to the ``romexp`` command while a solve is running.

Each case runs the console script on the tiny set with a planner from
tests/signal_planners (one long solve: Python that swallows the interrupt and returns a failed
plan; a real CasADi/IPOPT solve; in a 3-job sweep, one that turns the interrupt into a
RuntimeError, under SIGTERM), waits until the solve has started,
sends the real signal with ``os.kill`` and checks: exit code 130 (SIGINT) / 143 (SIGTERM),
the MLflow run KILLED with ``romexp.end_reason``, no metrics.json, no solver failure counted
anywhere. The sweep case checks that the remaining jobs never start and the parent is KILLED.
Without the interrupt handling the long call ends as a failed solve and the run goes on to
FINISHED with exit 0 (the bug of issue 11). All cases run concurrently (one module fixture);
the stop latency is measured by hand, not asserted (docs/index.md: Stopping a run).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import (
    FAST,
    all_runs,
    romexp_cmd,
    romexp_env,
    seed_store,
    split_runs,
    store_template,  # noqa: F401  (a fixture)
    tiny_cache,  # noqa: F401  (a fixture)
)
from helpers.models import ScriptedPlanner, dataset_from_basis, rotating_rom
from romexp import interrupts
from romexp.data.contract import FlowData
from romexp.estimators import EKFEstimator
from romexp.interfaces import PlanResult
from romexp.sim import Scenario, run_closed_loop

PLANNERS = Path(__file__).parent / "signal_planners"
CASES = {  # name: (planner mode, signal, sweep)
    "spin_int": ("spin", signal.SIGINT, False),
    "casadi_int": ("casadi", signal.SIGINT, False),
    "sweep_term": ("convert", signal.SIGTERM, True),
}


def _start(name: str, tmp: Path, cache: Path, template: Path):
    mode, _, sweep = CASES[name]
    root = seed_store(tmp / name, template)
    conf = root / "conf" / "planner"
    conf.mkdir(parents=True)
    marker = root / "solving"
    (conf / "long.yaml").write_text(
        f"_target_: signal_planners.LongSolvePlanner\nhorizon_h: 0.5\nmode: {mode}\nmarker: {marker}\nat_call: 1\n"
    )
    args = [f"hydra.searchpath=[file://{root / 'conf'}]", "planner=long", *FAST]
    if sweep:
        args = ["-m", *args, "seed=1,2,3"]
    proc = subprocess.Popen(
        romexp_cmd(args, root),
        cwd=root,
        env=romexp_env(cache, PLANNERS),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, root, marker


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory, tiny_cache, store_template):
    tmp = tmp_path_factory.mktemp("signals")
    running = {n: _start(n, tmp, tiny_cache, store_template) for n in CASES}
    seen, sent, out = {}, {}, {}
    deadline = time.monotonic() + 240
    while len(sent) < len(running) and time.monotonic() < deadline:  # signal each 0.3 s into its solve
        for name, (proc, _root, marker) in running.items():
            if name in sent:
                continue
            if proc.poll() is not None:
                pytest.fail(f"{name} ended before its solve: {proc.communicate()[1][-2000:]}")
            if marker.exists():
                seen.setdefault(name, time.monotonic())
                if time.monotonic() - seen[name] > 0.3:
                    os.kill(proc.pid, CASES[name][1])
                    sent[name] = time.monotonic()
        time.sleep(0.02)
    for name, (proc, root, _marker) in running.items():
        assert name in sent, f"{name}: the solve never started"
        try:
            stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:  # the interrupt was swallowed: the run went on
            proc.kill()
            stdout, stderr = proc.communicate()
        out[name] = {"rc": proc.returncode, "stdout": stdout, "stderr": stderr, "root": root}
    return out


@pytest.mark.cli
@pytest.mark.parametrize("name", ["spin_int", "casadi_int"])
def test_signal_during_a_solve_ends_the_run_killed(interrupted, name):
    o = interrupted[name]
    sig = CASES[name][1]
    assert o["rc"] == 128 + sig, o["stderr"][-3000:]
    assert f"interrupted by {sig.name}" in o["stderr"]
    assert "Traceback" not in o["stderr"]
    assert not (o["root"] / "run" / "metrics.json").exists()  # never recorded as a result
    assert "solver_failures" not in o["stdout"]  # no metrics table printed
    (run,) = all_runs(o["root"])
    assert run.info.status == "KILLED"
    assert run.data.tags["romexp.end_reason"] == sig.name
    assert "solver_failures" not in run.data.metrics and "d_f_km" not in run.data.metrics


@pytest.mark.cli
def test_sweep_terminated_starts_no_further_job_and_kills_its_parent(interrupted):
    o = interrupted["sweep_term"]  # the solver turned the interrupt into a RuntimeError
    assert o["rc"] == 143, o["stderr"][-3000:]
    assert "interrupted by SIGTERM" in o["stderr"] and "failed" not in o["stdout"]
    parents, children = split_runs(all_runs(o["root"]))
    assert len(parents) == 1 and parents[0].info.status == "KILLED"
    assert parents[0].data.tags["romexp.end_reason"] == "SIGTERM"
    assert len(children) == 1 and children[0].info.status == "KILLED"  # jobs 1 and 2 never started
    assert children[0].data.tags["romexp.end_reason"] == "SIGTERM"
    assert "romexp.error" not in children[0].data.tags  # not a failed job
    assert children[0].data.tags["mlflow.parentRunId"] == parents[0].info.run_id
    multi = o["root"] / "multi"
    assert sorted(p.name for p in multi.iterdir() if p.is_dir()) == ["0"]
    assert not (multi / "0" / "metrics.json").exists() and not (multi / "0" / "error.txt").exists()


@pytest.fixture
def handlers():
    old = {s: signal.getsignal(s) for s in interrupts.SIGNALS}
    for s in interrupts.SIGNALS:
        signal.signal(s, signal.SIG_DFL if s == signal.SIGTERM else signal.default_int_handler)
    yield
    for s, h in old.items():
        signal.signal(s, h)
    interrupts.reset()


def test_the_handler_raises_once_and_check_raises_it_again(handlers):
    assert interrupts.install()
    with pytest.raises(interrupts.Interrupted) as info:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    assert info.value.exit_code == 143 and interrupts.pending() == signal.SIGTERM
    os.kill(os.getpid(), signal.SIGINT)  # a second signal: no raise, the cleanup is not cut short
    time.sleep(0.01)
    with pytest.raises(interrupts.Interrupted, match="SIGTERM") as again:
        interrupts.check(RuntimeError("solver stopped"))  # what a solver made of it
    assert isinstance(again.value.__cause__, RuntimeError)
    interrupts.reset()
    interrupts.check()  # nothing pending: no raise


class _SwallowingPlanner(ScriptedPlanner):
    """Receives the signal during call 2 and, like CasADi, reports a failed solve (or raises)."""

    def __init__(self, raise_instead: bool):
        super().__init__(horizon_h=1.0, u=0.1)
        self.raise_instead = raise_instead

    def plan(self, x0, t, coeffs):
        if self.calls == 2:
            self.calls += 1
            interrupts._state["signum"] = signal.SIGINT  # what the handler records
            if self.raise_instead:
                raise RuntimeError("KeyboardInterruptException")
            return PlanResult(u=np.zeros(self.ctx.n_steps), x=np.zeros((self.ctx.n_steps + 1, 3)), success=False)
        return super().plan(x0, t, coeffs)


@pytest.mark.parametrize("raise_instead", [False, True])
def test_the_loop_turns_a_swallowed_signal_into_the_interrupt(basis, raise_instead):
    interrupts.reset()
    model = rotating_rom(basis)
    ds = dataset_from_basis(basis, model.forecast(np.sqrt(basis.energies), 3600.0, 5))
    sc = Scenario(duration_h=2.0, dt_min=10.0, start_km=(0.0, 0.0), start_alt_km=20.0, n_sensors=3)
    planner = _SwallowingPlanner(raise_instead)
    try:
        with pytest.raises(interrupts.Interrupted, match="SIGINT"):
            run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), planner, sc)
    finally:
        interrupts.reset()
    assert planner.calls == 3  # stopped right after the interrupted solve, no further step
    interrupts.reset()
    ok = run_closed_loop(FlowData(ds, ds), model, EKFEstimator(), ScriptedPlanner(u=0.1, fail_on={2}), sc)
    assert int((~ok.success).sum()) == 1  # without a signal the same failure is a solver failure
