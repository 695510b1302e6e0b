"""Every exception romexp raises on purpose, in one module, under one base ``RomexpError``.

Each class also derives from the built-in exception it has always been (``ValueError``,
``RuntimeError``, ``ConnectionError``), so ``except ValueError`` in a caller keeps working. The
modules that raise them re-export their names (``romexp.data.contract.DatasetError`` is
``romexp.errors.DatasetError``). The console scripts (``romexp.cli``) turn a ``RomexpError`` into
one line and a hint chosen by its type (``HINTS``).
"""

from __future__ import annotations


class RomexpError(Exception):
    """The base of every romexp error: a problem with the user's input, data, config or store,
    reported by the message (which names the key, file or argument and the fix)."""


class ConfigError(RomexpError, ValueError):
    """A component could not be built from its config group; the message names the group."""


class ConfigTypeError(RomexpError, ValueError):
    """A config value has the wrong type or a key is unknown; the message says what is allowed."""


class ScenarioError(RomexpError, ValueError):
    """A scenario value is not allowed; the message names the key, the value and the fix."""


class ActuatorError(RomexpError, ValueError):
    """An actuator setting or table is not usable; the message names the key or file and the fix."""


class DatasetError(RomexpError, ValueError):
    """A flow dataset breaks the contract; the message names the dataset, field and fix."""


class ERA5Error(DatasetError):
    """An ERA5 input cannot be used; the message names the file, the variable and the problem."""


class StratoError(ERA5Error):
    """The strato data cannot be used (an ERA5Error whose hint points to data.dir, not data.paths).
    An instance may carry its own ``hint`` (the ERA5 reader's, when it had one)."""

    hint = "check data.dir (the strato data directory, docs/paths.md) and data.train_episodes / data.test_episode"


class DownloadError(RomexpError, RuntimeError):
    """An ERA5 download request cannot be built or sent; the message says what to do."""


class TrackingStoreError(RomexpError, ConnectionError):
    """The tracking store cannot be reached or opened (reported when a run starts)."""


class NavigatorError(RomexpError, ValueError):
    """A navigator argument is not usable; the message names it and the fix."""


class ForecastError(RomexpError, ValueError):
    """The navigator's forecast is not usable; the message names the argument and the fix."""


HINT_CONFIG = "romexp --help lists the groups, options and keys; romexp --cfg job prints the composed config"
# the hint printed under an error's one line, by type (the most derived class listed wins)
HINTS: dict[type[RomexpError], str] = {
    ConfigError: HINT_CONFIG,
    ConfigTypeError: HINT_CONFIG,
    ScenarioError: HINT_CONFIG,
    ActuatorError: "check scenario.actuator (romexp --cfg job prints it)",
    DatasetError: "check the data.* keys (romexp --cfg job) and the data files",
    ERA5Error: "check data.paths and the variables in the files (docs/data.md: ERA5 data)",
    StratoError: StratoError.hint,
    DownloadError: "romexp-era5 --help lists the options",
    TrackingStoreError: "tracking=none runs without a store",
    NavigatorError: "help(romexp.agent.Navigator) states the arguments and units",
    ForecastError: "help(romexp.agent.prepare_forecast) states the layouts it reads",
    RomexpError: HINT_CONFIG,
}


def hint_for(exc: BaseException) -> str | None:
    """The hint of ``exc``'s most derived class in ``HINTS``; None when it is no ``RomexpError``."""
    for cls in type(exc).__mro__:
        if cls in HINTS:
            return HINTS[cls]
    return None
