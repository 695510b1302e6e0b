"""romexp-ble: arguments, set-up errors and the table; the BLE episodes themselves need BLE's venv."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from romexp.ble import stats
from romexp.ble.runner import BLERunError, converse, find_ble_python, main, navigator_config, parse_seeds

ANCHORS = Path(__file__).resolve().parents[3] / "shared" / "ble" / "anchors-1000-1019.json"
STRATO = Path(__file__).resolve().parents[3] / "shared" / "data" / "strato"


def test_parse_seeds():
    assert parse_seeds("1000-1003") == [1000, 1001, 1002, 1003]
    assert parse_seeds("1000,1005-1006") == [1000, 1005, 1006]
    for bad in ("1003-1000", "abc", "1000-", "1000,1000"):
        with pytest.raises(BLERunError, match="--seeds"):
            parse_seeds(bad)


def test_missing_ble_is_one_line_with_the_fix(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("ROMEXP_BLE_PYTHON", raising=False)
    monkeypatch.chdir(tmp_path)
    import romexp.ble.runner as runner

    monkeypatch.setattr(runner.romexp, "__file__", str(tmp_path / "romexp" / "__init__.py"))
    with pytest.raises(BLERunError, match="make ble-setup"):
        find_ble_python(None)
    with pytest.raises(SystemExit) as e:
        main(["--seeds", "1000", "--out", str(tmp_path / "x.json"), "--agents", "station_seeker"])
    assert e.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("romexp-ble: BLE is not set up")


def test_bad_seed_range_and_agents_fail_before_any_episode(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--seeds", "1010-1000", "--out", str(tmp_path / "x.json")])
    assert "--seeds='1010-1000'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--seeds", "1000", "--out", str(tmp_path / "x.json"), "--agents", "romexp,dqn"])
    assert "--agents" in capsys.readouterr().err


def test_continuous_truth_only_in_romexps_simulator(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--seeds", "1000", "--out", str(tmp_path / "x.json"), "--agents", "stay", "--truth", "continuous"])
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["romexp-ble: --truth continuous: only with --sim romexp (BLE's simulator has its own truth)"]
    assert not (tmp_path / "x.json").exists()


@pytest.mark.slow
@pytest.mark.skipif(not STRATO.is_dir(), reason="the shared strato set is not beside the repository")
def test_continuous_truth_flies_bles_draws_from_the_starts_file(tmp_path):
    """--truth continuous: the episode's truth is the forecast plus the error of the draws BLE recorded for
    the seed at its start (the same episode as romexp.sim.pressure_balloon by hand), not the truth file's."""
    from romexp.sim import pressure_balloon as pb
    from romexp.sim.wind_error import SimplexWindError

    starts = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "ble_runs" / "starts.json"
    common = ["--sim", "romexp", "--data", str(STRATO), "--starts", str(starts), "--seeds", "1001"]
    common += ["--agents", "stay", "--max-steps", "200"]
    main([*common, "--out", str(tmp_path / "c.json"), "--truth", "continuous"])
    main([*common, "--out", str(tmp_path / "g.json")])
    got = json.loads((tmp_path / "c.json").read_text())["agents"]["stay"]
    grid = json.loads((tmp_path / "g.json").read_text())["agents"]["stay"]["results"]["1001"]
    assert (
        got["truth"] == "continuous" and "truth" not in json.loads((tmp_path / "g.json").read_text())["agents"]["stay"]
    )
    r = got["results"]["1001"]
    init = json.loads(starts.read_text())["agents"]["ble_starts"]["results"]["1001"]["initial"]
    ep = pb.strato_episode(STRATO, 1)
    assert ep["seed"] == 1001
    ep = {**ep, "lat_deg": init["lat_deg"], "lon_deg": init["lon_deg"]}
    import datetime as dt

    from romexp.agent.simple import StayController

    truth = pb.ForecastPlusError(ep["forecast"], SimplexWindError.from_record(init["noise"]))
    want = pb.run_episode(
        StayController(), ep, (init["x_km"], init["y_km"], init["pressure_pa"]), r["initial"]["ceiling_pa"],
        start_date_time=dt.datetime.fromisoformat(init["date_time"]), seed=1001, max_steps=200, truth=truth,
        p_floor_pa=init["p_floor_pa"], p_low_pa=init["p_low_pa"],
    )  # fmt: skip
    assert r["final_dist_km"] == pytest.approx(want["final_dist_km"], rel=1e-12)
    assert abs(r["final_dist_km"] - grid["final_dist_km"]) > 1.0  # the truth file's field is another one


@pytest.mark.skipif(not STRATO.is_dir(), reason="the shared strato set is not beside the repository")
def test_bles_measured_ceiling_from_a_starts_file_replaces_the_drawn_one(tmp_path):
    """benchmarks/ble_ceilings.py's file among --starts gives each seed BLE's balloon's ceiling (it is
    merged into the seed's start); without it the ceiling is drawn from the seed."""
    starts = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "ble_runs" / "starts.json"
    ceil = tmp_path / "ceilings.json"
    rec = {"1001": {"seed": 1001, "initial": {"ble_ceiling_pa": 7321.0}}}
    ceil.write_text(json.dumps({"agents": {"ceiling": {"kind": "always_up", "results": rec}}}))
    common = ["--sim", "romexp", "--data", str(STRATO), "--seeds", "1001", "--agents", "greedy", "--max-steps", "120"]
    main([*common, "--starts", str(starts), str(ceil), "--out", str(tmp_path / "c.json")])
    main([*common, "--starts", str(starts), "--out", str(tmp_path / "d.json")])
    got = json.loads((tmp_path / "c.json").read_text())["agents"]["greedy"]
    drawn = json.loads((tmp_path / "d.json").read_text())["agents"]["greedy"]
    assert got["ceilings"] == "ble" and "ceilings" not in drawn
    r = got["results"]["1001"]
    assert r["initial"]["ceiling_pa"] == 7321.0  # the value run_episode flew with
    assert drawn["results"]["1001"]["initial"]["ceiling_pa"] != 7321.0


def test_navigator_presets():
    cfg = navigator_config(["experiment=ble"])
    assert cfg["_target_"] == "romexp.agent.PressureNavigator"
    raw = navigator_config(["experiment=ble", "navigator.correction=null"])
    assert raw["correction"] is None
    with pytest.raises(BLERunError, match="no navigator node"):
        navigator_config(["experiment=twin"])


def test_paired_statistics_by_hand():
    a = {"1": {"twr50": 0.5}, "2": {"twr50": 0.7}, "3": {"twr50": 0.2}}
    b = {"1": {"twr50": 0.4}, "2": {"twr50": 0.3}, "4": {"twr50": 0.9}}
    m, e, n = stats.paired(a, b)
    assert n == 2 and m == pytest.approx(0.25) and e == pytest.approx(np.std([0.1, 0.4], ddof=1) / np.sqrt(2))
    res = {k: {**v, "controller_s": 1.0, "act_p50_ms": 1.0, "act_p95_ms": 2.0} for k, v in a.items()}
    text = stats.table(
        {"agents": {"nav": {"results": res}, "ss": {"results": {k: {**v, "controller_s": 0.5} for k, v in b.items()}}}}
    )
    assert "nav - ss: +0.250" in text and "0.467 +- 0.145" in text


BLE_PY = os.environ.get("ROMEXP_BLE_PYTHON", "")


@pytest.mark.skipif(not Path(BLE_PY).is_file(), reason="BLE's virtualenv: make test-ble (ROMEXP_BLE_PYTHON)")
@pytest.mark.skipif(
    not ANCHORS.is_file(), reason="the shared BLE harness's anchors (shared/ble) are not beside the checkout"
)
def test_station_seeker_equals_the_harness_anchors(tmp_path):
    """BLE's StationSeeker through romexp-ble gives the shared harness's TWR50 to the digit (seeds 1000-1002)."""
    anchors = json.loads(ANCHORS.read_text())["twr50"]["station_seeker"]
    out = tmp_path / "ss.json"
    cmd = [sys.executable, "-m", "romexp.ble.runner", "--seeds", "1000-1002", "--workers", "2", "--out", str(out)]
    subprocess.run([*cmd, "--agents", "station_seeker"], check=True, timeout=1800)
    res = json.loads(out.read_text())["agents"]["station_seeker"]["results"]
    for s in ("1000", "1001", "1002"):
        assert round(res[s]["twr50"], 4) == anchors[s]


def test_merge_unions_the_seeds_of_an_agent():
    a = {"agents": {"ss": {"results": {"1": {"twr50": 0.1}, "2": {"twr50": 0.2}}}}}
    b = {"agents": {"ss": {"results": {"2": {"twr50": 0.3}, "3": {"twr50": 0.4}}}, "x": {"results": {}}}}
    m = stats.merge([a, b])["agents"]
    assert {k: v["twr50"] for k, v in m["ss"]["results"].items()} == {"1": 0.1, "2": 0.3, "3": 0.4}
    assert "x" in m


def test_overrides_tweak_the_ble_preset_unless_they_name_one():
    from romexp.ble.runner import navigator_config, with_preset

    assert with_preset([]) == ["experiment=ble"]
    assert with_preset(["navigator.correction=null"]) == ["experiment=ble", "navigator.correction=null"]
    assert with_preset(["+experiment=ble", "navigator.spread=1"]) == ["+experiment=ble", "navigator.spread=1"]
    raw = navigator_config(with_preset(["navigator.correction=null"]))
    assert raw["correction"] is None and raw["_target_"] == "romexp.agent.PressureNavigator"


def _children(pid: int) -> list[int]:
    """Every descendant of pid, from each process's parent id in /proc/<k>/stat (the per-task
    `children` file is missing on kernels built without CONFIG_PROC_CHILDREN and in some sandboxes)."""
    parent: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue  # the process ended while we looked
        parent[int(stat.parent.name)] = int(fields[1])
    kids = [k for k, p in parent.items() if p == pid]
    return kids + [g for k in kids for g in _children(k)]


@pytest.mark.slow
@pytest.mark.skipif(not STRATO.is_dir() or not Path("/proc/self/task").is_dir(), reason="strato set, Linux /proc")
def test_sigterm_stops_the_workers_and_keeps_what_finished(tmp_path):
    """SIGTERM to romexp-ble ends its worker processes too (none is left running an episode), says
    so in one line, and leaves --out a results file that records no unfinished episode."""
    import signal
    import time

    out = tmp_path / "r.json"
    cmd = [sys.executable, "-m", "romexp.ble.runner", "--sim", "romexp", "--data", str(STRATO), "--seeds", "1000-1001"]
    proc = subprocess.Popen(
        [*cmd, "--out", str(out), "--agents", "romexp", "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(_children(proc.pid)) < 2:
        time.sleep(0.5)
    time.sleep(5.0)  # both workers are in their episode (one takes tens of seconds)
    if proc.poll() is not None:
        pytest.fail(f"romexp-ble ended before the signal (exit {proc.returncode}): {proc.communicate()[1]}")
    kids = _children(proc.pid)
    assert len(kids) >= 2, f"romexp-ble has {len(kids)} worker processes; expected 2"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert err.strip().splitlines()[-1].startswith("romexp-ble: interrupted:"), err
    time.sleep(0.5)
    alive = [k for k in kids if Path(f"/proc/{k}").exists() and "zombie" not in Path(f"/proc/{k}/status").read_text()]
    assert alive == []
    data = json.loads(out.read_text())
    assert all(not v.get("results") for v in data["agents"].values())  # nothing finished, nothing recorded


@pytest.mark.skipif(not Path(BLE_PY).is_file(), reason="BLE's virtualenv: make test-ble (ROMEXP_BLE_PYTHON)")
@pytest.mark.skipif(not STRATO.is_dir(), reason="the shared strato set is not beside the repository")
def test_continuous_truth_is_the_wind_bles_balloon_measures():
    """Along a BLE episode (seed 1001, climbing, sinking and staying in turns, 200 steps) the drift BLE's
    balloon measures equals romexp's continuous truth (forecast + BLE's recorded error draws) at the
    same place and time within the strato files' 0.01-m/s rounding; the truth files' grid does not."""
    from romexp.sim import pressure_balloon as pb
    from romexp.sim.wind_error import SimplexWindError

    starts = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "ble_runs" / "starts.json"
    init = json.loads(starts.read_text())["agents"]["ble_starts"]["results"]["1001"]["initial"]
    ep = pb.strato_episode(STRATO, 1)
    truth = pb.ForecastPlusError(ep["forecast"], SimplexWindError.from_record(init["noise"]))
    grid = pb.FieldReader(ep["truth"])
    worker = Path(__file__).resolve().parents[2] / "romexp" / "ble" / "worker.py"
    cmd = [BLE_PY, str(worker), "--agent", "pipe", "--seeds", "1001", "--max-steps", "200"]
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    rows = []

    class Recorder:  # up, down, stay in turns; the measured drift beside both truths at its place and time
        def begin(self, env):
            pass

        def act(self, state):
            m = state["measured"]
            if m is not None:
                at = (m["x_km"] * 1e3, m["y_km"] * 1e3, m["pressure_pa"], m["time_s"])
                rows.append([m["u"], m["v"], *truth(*at), *grid(*at)])
            return (2, 0, 1)[((state["step"] + 1) // 20) % 3]

    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )
    assert len(converse(proc, Recorder())) == 1
    proc.wait(60)
    a = np.array(rows)
    assert len(a) == 199 and np.sqrt((a[:, :2] ** 2).mean()) > 1.0
    assert np.abs(a[:, :2] - a[:, 2:4]).max() < 0.01
    assert np.sqrt(((a[:, :2] - a[:, 4:6]) ** 2).mean()) > 0.3  # the grid's field between its levels is another
