"""romexp-era5: the requests it builds, and that it fails at once without cdsapi, credentials or network."""

from __future__ import annotations

import json
import sys
import types
from typing import ClassVar

import pytest

from romexp.data import era5_download as dl


def test_paper_request():
    req = dl.build_request(["2023-03-09", "2023-03-01"])
    assert req == {
        "product_type": ["reanalysis"],
        "variable": ["u_component_of_wind", "v_component_of_wind", "vertical_velocity", "temperature", "geopotential"],
        "year": ["2023"],
        "month": ["03"],
        "day": ["01", "09"],
        "time": [f"{h:02d}:00" for h in range(24)],
        "pressure_level": ["10", "20", "30", "50", "70", "100", "125"],
        "area": [50.0, -82.0, 48.0, -80.0],
        "data_format": "netcdf",
        "download_format": "unarchived",
    }


def test_requests_are_grouped_by_month_and_checked():
    plan = dl.plan_requests(["2023-01-31", "2023-02-01", "2023-01-05"], hours=[0, 12])
    assert [n for n, _ in plan] == ["era5_2023-01.nc", "era5_2023-02.nc"]
    assert plan[0][1]["day"] == ["05", "31"] and plan[1][1]["day"] == ["01"]
    assert plan[0][1]["time"] == ["00:00", "12:00"]
    with pytest.raises(dl.DownloadError, match="one request per month"):
        dl.build_request(["2023-01-31", "2023-02-01"])
    with pytest.raises(dl.DownloadError, match="not ERA5 levels"):
        dl.build_request(["2023-01-31"], levels_hpa=[10, 15])
    with pytest.raises(dl.DownloadError, match=r"\[N, W, S, E\]"):
        dl.build_request(["2023-01-31"], area=[48, -82, 50, -80])


def test_random_days_reproducible():
    a = dl.parse_days(["random:36:2023-01-01:2023-06-30"], seed=3)
    assert len(a) == 36 == len(set(a)) and a == sorted(a)
    assert str(a[0]) >= "2023-01-01" and str(a[-1]) <= "2023-06-30"
    assert a == dl.parse_days(["random:36:2023-01-01:2023-06-30"], seed=3)
    assert a != dl.parse_days(["random:36:2023-01-01:2023-06-30"], seed=4)
    assert len(dl.parse_days(["2023-01-01/2023-01-03", "2023-01-02"], 0)) == 3
    assert dl.parse_hours(["0-3,12", "23"]) == [0, 1, 2, 3, 12, 23]


def test_dry_run_prints_the_requests(capsys, tmp_path):
    assert dl.main(["--days", "2023-01-05", "2023-02-07", "--hours", "0-2", "--out", str(tmp_path), "--dry-run"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dataset"] == "reanalysis-era5-pressure-levels"
    assert [r["target"] for r in out["requests"]] == [
        str(tmp_path / "era5_2023-01.nc"),
        str(tmp_path / "era5_2023-02.nc"),
    ]
    assert out["requests"][1]["request"]["time"] == ["00:00", "01:00", "02:00"]
    assert not any(tmp_path.iterdir())


@pytest.fixture
def no_credentials(monkeypatch, tmp_path):
    monkeypatch.setenv("HOME", str(tmp_path))
    for k in ("CDSAPI_URL", "CDSAPI_KEY", "CDSAPI_RC"):
        monkeypatch.delenv(k, raising=False)
    return tmp_path


def test_fails_at_once_without_cdsapi(no_credentials, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "cdsapi", None)  # import cdsapi -> ImportError
    assert dl.main(["--days", "2023-01-05", "--out", str(no_credentials / "out")]) == 2
    err = capsys.readouterr().err
    assert "cdsapi is not installed" in err and "romexp[era5]" in err


class _FakeClient:
    calls: ClassVar[list] = []  # every retrieve() of any client (reset by the fixture)

    def __init__(self, url=None, key=None, **kw):
        self.url, self.key = url, key

    def retrieve(self, name, request, target):
        _FakeClient.calls.append((name, request, target, self.url, self.key))
        open(target, "wb").close()


@pytest.fixture
def fake_cdsapi(monkeypatch):
    _FakeClient.calls = []
    monkeypatch.setitem(sys.modules, "cdsapi", types.SimpleNamespace(Client=_FakeClient))
    return _FakeClient


def test_fails_at_once_without_credentials(no_credentials, fake_cdsapi, capsys):
    assert dl.main(["--days", "2023-01-05", "--out", str(no_credentials / "out")]) == 2
    err = capsys.readouterr().err
    assert "no CDS credentials" in err and ".cdsapirc" in err and "CDSAPI_URL" in err
    assert not fake_cdsapi.calls


def test_fails_at_once_without_network(no_credentials, fake_cdsapi, monkeypatch, capsys):
    (no_credentials / ".cdsapirc").write_text("url: https://cds.invalid/api\nkey: abc\n")

    def refuse(addr, timeout=None):  # no network, and the test never uses it
        raise OSError("[Errno 101] Network is unreachable")

    monkeypatch.setattr(dl.socket, "create_connection", refuse)
    assert dl.main(["--days", "2023-01-05", "--out", str(no_credentials / "out")]) == 2
    assert "cannot reach cds.invalid:443" in capsys.readouterr().err
    assert not fake_cdsapi.calls


def test_downloads_with_credentials(no_credentials, fake_cdsapi, monkeypatch, capsys):
    monkeypatch.setenv("CDSAPI_URL", "https://cds.example/api")
    monkeypatch.setenv("CDSAPI_KEY", "secret")
    monkeypatch.setattr(dl, "check_reachable", lambda url: None)
    out = no_credentials / "out"
    assert dl.main(["--days", "2023-01-05", "2023-02-07", "--out", str(out)]) == 0
    assert [c[2] for c in fake_cdsapi.calls] == [str(out / "era5_2023-01.nc"), str(out / "era5_2023-02.nc")]
    name, req, _, url, key = fake_cdsapi.calls[0]
    assert name == "reanalysis-era5-pressure-levels" and req["area"] == [50.0, -82.0, 48.0, -80.0]
    assert (url, key) == ("https://cds.example/api", "secret")
    assert "experiment=paper_era5" in capsys.readouterr().out
    # existing files are kept
    assert dl.main(["--days", "2023-01-05", "--out", str(out)]) == 0
    assert len(fake_cdsapi.calls) == 2
