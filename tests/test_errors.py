"""romexp.errors: one base for every romexp error, the old import locations, messages by type."""

from __future__ import annotations

import inspect

import pytest

from romexp import errors
from romexp.cli import friendly_errors, user_message


def _classes():
    return [c for _, c in inspect.getmembers(errors, inspect.isclass) if issubclass(c, BaseException)]


def test_every_error_derives_from_the_base_and_has_a_hint():
    classes = _classes()
    assert len(classes) >= 11
    for cls in classes:
        assert issubclass(cls, errors.RomexpError), cls
        assert errors.hint_for(cls("x")) is not None, cls


def test_builtin_bases_are_kept():
    assert issubclass(errors.ConfigError, ValueError)
    assert issubclass(errors.ERA5Error, errors.DatasetError)
    assert issubclass(errors.TrackingStoreError, ConnectionError)
    assert issubclass(errors.DownloadError, RuntimeError)


def test_old_import_locations_are_the_same_classes():
    from romexp.agent import ForecastError, NavigatorError
    from romexp.configcheck import ConfigTypeError
    from romexp.data.contract import DatasetError
    from romexp.data.era5 import ERA5Error
    from romexp.data.era5_download import DownloadError
    from romexp.experiment import ConfigError
    from romexp.sim.actuator import ActuatorError
    from romexp.sim.scenario import ScenarioError
    from romexp.tracking.mlflow_tracker import TrackingStoreError

    assert ForecastError is errors.ForecastError
    assert NavigatorError is errors.NavigatorError
    assert ConfigTypeError is errors.ConfigTypeError
    assert DatasetError is errors.DatasetError
    assert ERA5Error is errors.ERA5Error
    assert DownloadError is errors.DownloadError
    assert ConfigError is errors.ConfigError
    assert ActuatorError is errors.ActuatorError
    assert ScenarioError is errors.ScenarioError
    assert TrackingStoreError is errors.TrackingStoreError


def test_user_message_by_type_not_by_name():
    msg = user_message(errors.ERA5Error("file a.nc:\n  no variable u"))
    assert msg is not None
    line, hint = msg.split("\n")
    assert line == "romexp: file a.nc: no variable u"
    assert hint.startswith("hint: check data.paths")
    assert "data.* keys" in user_message(errors.DatasetError("x"))  # the parent's own hint

    class Mine(errors.DatasetError):  # a user's subclass: its nearest listed parent's hint
        pass

    assert "data.* keys" in user_message(Mine("y"))

    class ConfigError(ValueError):  # same name, not a romexp error: a traceback
        pass

    assert user_message(ConfigError("z")) is None
    assert user_message(ValueError("z")) is None


def test_friendly_errors_exits_with_one_line(monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)

    @friendly_errors
    def task(cfg):
        raise errors.ScenarioError("scenario.dt_min=0: must be > 0")

    with pytest.raises(SystemExit) as info:
        task(None)
    assert str(info.value.code).startswith("romexp: scenario.dt_min=0: must be > 0\nhint: ")

    @friendly_errors
    def bug(cfg):
        raise KeyError("a bug")

    with pytest.raises(KeyError):
        bug(None)
