"""What a run prints (romexp.console): progress as a bar in a terminal and as periodic lines in a
log, library chatter and warnings only in the job's log file, the run's MLflow link, --version."""

from __future__ import annotations

import io
import logging
import subprocess
import warnings

import pytest

from helpers.cli import BIN, FAST, romexp_env, run_romexp, seed_store, store_template, tiny_cache  # noqa: F401
from romexp import __version__
from romexp.console import PACKAGE_DIR, ConsoleFilter, Progress, track


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_periodic_lines_not_a_bar(monkeypatch):
    stream = io.StringIO()  # not a TTY, no logging configured: lines on the stream
    monkeypatch.setattr(logging.getLogger(), "handlers", [])
    clock = iter(range(0, 10_000, 7))  # 7 s per step
    monkeypatch.setattr("romexp.console.time.monotonic", lambda: float(next(clock)))
    items = list(track(range(20), 20, "closed loop", "step", every_s=30, stream=stream))
    assert items == list(range(20))
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue() and 4 <= len(lines) <= 6, lines
    assert lines[0].startswith("closed loop: 5/20 step (25%), 35s elapsed, ~1m45s left")
    assert lines[-1].startswith("closed loop: 20/20 step (100%), done in")
    assert max(len(ln) for ln in lines) < 120
    # a loop that stops early (an error, Ctrl-C: the generator is closed) says nothing about 'done'
    stream.truncate(0)
    stream.seek(0)
    gen = track(range(20), 20, "closed loop", "step", every_s=30, stream=stream)
    for k in gen:
        if k == 10:
            break
    gen.close()
    lines = stream.getvalue().splitlines()
    assert lines and not any("done" in ln for ln in lines), lines


def test_a_short_loop_in_a_log_prints_nothing_and_a_terminal_gets_a_bar(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(logging.getLogger(), "handlers", [])
    list(track(range(5), 5, "closed loop", "step", stream=stream))
    assert stream.getvalue() == ""
    tty = _Tty()
    p = Progress(3, "closed loop", "step", stream=tty)
    assert p.mode == "bar"
    for _ in range(3):
        p.update()
    p.close()
    assert "closed loop" in tty.getvalue() and "\r" in tty.getvalue()
    off = Progress(3, "x", stream=tty, enabled=False)
    off.update()
    off.close()
    assert off.mode == "off"


def test_console_filter_keeps_romexp_and_errors_drops_library_chatter():
    f = ConsoleFilter()

    def rec(name, level, msg="m", args=None):
        return logging.LogRecord(name, level, __file__, 1, msg, args, None)

    assert f.filter(rec("romexp.data.era5", logging.INFO))
    assert f.filter(rec("__main__", logging.INFO))
    assert not f.filter(rec("mlflow.store.db.utils", logging.INFO))
    assert not f.filter(rec("alembic.runtime.migration", logging.INFO))
    assert not f.filter(rec("matplotlib.font_manager", logging.WARNING))
    assert f.filter(rec("mlflow", logging.ERROR))
    third = rec("py.warnings", logging.WARNING, "%s", ("scipy/optimize.py:3: OptimizeWarning: x",))
    assert not f.filter(third)
    own = rec("py.warnings", logging.WARNING, "%s", ("x",))
    own.romexp_own = True
    assert f.filter(own)


def test_warnings_are_marked_by_who_raised_them(monkeypatch):
    import scipy.optimize

    from romexp import console

    records = []
    handler = logging.Handler()
    handler.emit = records.append
    logging.getLogger("py.warnings").addHandler(handler)
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)
    try:
        console.capture_warnings()
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = console._showwarning  # catch_warnings restored the original
            # scipy raises it, from a call in this file: a library's warning
            scipy.optimize.curve_fit(lambda x, a: a + 0 * x, [0.0], [1.0], p0=[0.5])  # 1 point, 1 parameter
            exec(compile("import warnings; warnings.warn('own')", PACKAGE_DIR + "fake.py", "exec"))
    finally:
        logging.getLogger("py.warnings").removeHandler(handler)
    marks = {("OptimizeWarning" in r.getMessage(), r.romexp_own) for r in records}
    assert (True, False) in marks and (False, True) in marks, [(r.getMessage(), r.romexp_own) for r in records]


@pytest.mark.cli
def test_version_is_romexps(tmp_path):
    for flag in ("--version", "-V"):
        r = subprocess.run([str(BIN / "romexp"), flag], capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert r.returncode == 0 and r.stdout.strip() == f"romexp {__version__}", r.stdout + r.stderr


WARNING_PLANNER = """
import warnings

from scipy.optimize import OptimizeWarning

from romexp.planners.baselines import HoldPlanner


class WarningPlanner(HoldPlanner):
    def plan(self, x0, t, coeffs):
        warnings.warn("Covariance of the parameters could not be estimated", OptimizeWarning, stacklevel=1)
        return super().plan(x0, t, coeffs)
"""


@pytest.mark.cli
def test_a_single_run_prints_its_mlflow_link_and_keeps_chatter_in_its_log(tmp_path, tiny_cache, store_template):
    root = seed_store(tmp_path / "r", store_template)
    lib = tmp_path / "lib"  # a library that warns (as scipy's curve_fit does in a strato run)
    (lib / "planner").mkdir(parents=True)
    (lib / "warning_planner.py").write_text(WARNING_PLANNER)
    (lib / "planner" / "warns.yaml").write_text("_target_: warning_planner.WarningPlanner\nhorizon_h: 0.5\n")
    args = [*FAST, "progress=true", f"hydra.searchpath=[file://{lib}]", "planner=warns"]
    r = run_romexp(args, root, tiny_cache, timeout=900, pythonpath=lib)
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout + r.stderr
    from helpers.cli import all_runs

    (run,) = all_runs(root)
    eid, rid = run.info.experiment_id, run.info.run_id
    want = f"MLflow run: http://127.0.0.1:5000/#/experiments/{eid}/runs/{rid}?workflowType=machine_learning"
    assert want in r.stdout
    assert f"mlflow ui --backend-store-uri sqlite:///{root / 'mlflow.db'}" in r.stdout
    log = root / "run" / "romexp.log"
    assert f"log (warnings and library messages too): {log}" in r.stdout
    # MLflow's and alembic's INFO lines and a library's warning: in the log file, not on the console
    assert "INFO mlflow" not in out and "[mlflow" not in out and "alembic" not in out
    assert "OptimizeWarning" not in out and "Covariance" not in out
    text = log.read_text()
    assert "OptimizeWarning: Covariance of the parameters could not be estimated" in text
    assert "\r" not in out and max(len(ln) for ln in out.splitlines()) < 400


@pytest.mark.parametrize("preset", ["strato_48h", "twin", "paper_table", "paper_era5"])
def test_every_preset_makes_figures_in_a_single_run(preset):
    from hydra import compose, initialize_config_dir

    from romexp.app import CONF_DIR
    from romexp.experiment import per_run_extra

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"experiment={preset}"])
    assert cfg.figures is None and cfg.skill.enabled is None  # null: a single run's figures, not a sweep's
    assert per_run_extra(cfg.figures) and cfg.progress is True
