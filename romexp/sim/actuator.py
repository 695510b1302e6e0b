"""The balloon's vertical actuation: which vertical speeds u (m/s, up positive) it can apply.

Every actuator answers, vectorised over the altitude z (m):
- ``bounds(z) -> (u_lo, u_hi)`` with u_lo <= 0 <= u_hi (m/s): the sink and climb limits;
- ``apply(u, z)``: the speed actually applied for a whole step from altitude z, given a
  requested u: clip(u, u_lo(z), u_hi(z)), or, when ``discrete``, the nearest of the commands;
- ``commands(z, n=3) -> (..., n)``: ascending speeds a planner may choose from. Discrete:
  always the three commands {down, stay, up} = {u_lo(z), 0, u_hi(z)} (``n`` ignored).
  Continuous: ``n`` (odd, >= 3) levels, m = (n - 1) / 2 evenly spaced on each side,
  u_lo [1, (m-1)/m, .., 1/m], 0, u_hi [1/m, .., 1];
- ``u_max`` (m/s): the largest speed anywhere, the planners' normaliser of u;
- ``check_band(z_lo, z_hi)``: raise ``ActuatorError`` unless the actuator is defined over the
  whole altitude band [z_lo, z_hi] (m).

``Symmetric(u_max_mps)``: the paper's |u| <= u_max at every altitude (the default).
``RateTable(path)``: climb and sink limits by altitude read from a CSV with the columns
``altitude_km``, ``climb_mps``, ``sink_mps`` (both >= 0, sink as a magnitude: u_lo = -sink);
other columns and ``#`` comment lines are ignored, rows may come in any order. Between rows
the limits are interpolated linearly in altitude; outside the table's range they are held at
the nearest row's values (constant extrapolation). That hold is only ever used transiently
(an agent starting outside the band): a scenario whose altitude band is not inside the
table's range is refused by ``check_band`` (``romexp.sim.scenario`` calls it before the data
are loaded when the band is given in km, else right after). A relative ``path`` is looked up
in the working directory, then the repository root, then the package directory (so
``romexp/data/actuator_rates.csv``, the superpressure balloon's table shipped with romexp, works
from anywhere). ``scale`` multiplies both rates (e.g. a faster model balloon).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from romexp.conventions import KM
from romexp.errors import ActuatorError

PACKAGE_DIR = Path(__file__).resolve().parents[1]
REPO_ROOT = PACKAGE_DIR.parent
DEFAULT_TABLE = "romexp/data/actuator_rates.csv"
"""The superpressure balloon's rates (copy of the shared strato/actuator_rates.csv, 14.9-19.7 km)."""


class _Base:
    discrete: bool = False
    u_max: float

    def bounds(self, z) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - overridden
        raise NotImplementedError

    def apply(self, u, z) -> np.ndarray:
        """The applied speed (m/s) for requested ``u`` at altitude ``z`` (broadcast together)."""
        u = np.asarray(u, float)
        lo, hi = self.bounds(z)
        if not self.discrete:
            return np.clip(u, lo, hi)
        u, lo, hi = np.broadcast_arrays(u, lo, hi)
        out = np.where(np.abs(u - lo) < np.abs(u), lo, 0.0)  # down beats stay only if nearer
        return np.where(np.abs(u - hi) < np.abs(u - out), hi, out)  # ties go to the smaller |u|

    def commands(self, z, n: int = 3) -> np.ndarray:
        """Ascending candidate speeds (..., n) at altitudes z (module docstring)."""
        lo, hi = self.bounds(z)
        if self.discrete:
            n = 3
        elif not (isinstance(n, (int, np.integer)) and n >= 3 and n % 2 == 1):
            raise ActuatorError(f"commands: n={n!r} must be an odd integer >= 3")
        m = (n - 1) // 2
        f = np.arange(1, m + 1) / m
        return np.concatenate([lo[..., None] * f[::-1], np.zeros(np.shape(lo) + (1,)), hi[..., None] * f], axis=-1)

    def check_band(self, z_lo: float, z_hi: float) -> None:
        """Symmetric and other altitude-independent actuators cover every band."""


class Symmetric(_Base):
    """|u| <= u_max_mps at every altitude (the seed paper's bound); ``discrete``: {-u_max, 0, u_max}."""

    def __init__(self, u_max_mps: float = 1.0, discrete: bool = False) -> None:
        if isinstance(u_max_mps, bool) or not (
            isinstance(u_max_mps, (int, float)) and np.isfinite(u_max_mps) and u_max_mps > 0
        ):
            raise ActuatorError(f"scenario.actuator.u_max_mps={u_max_mps!r}: must be a positive number")
        self.u_max_mps = float(u_max_mps)
        self.u_max = self.u_max_mps
        self.discrete = bool(discrete)

    def bounds(self, z) -> tuple[np.ndarray, np.ndarray]:
        shape = np.shape(z)
        return np.full(shape, -self.u_max), np.full(shape, self.u_max)

    def __repr__(self) -> str:
        return f"Symmetric(u_max_mps={self.u_max_mps:g}, discrete={self.discrete})"


def resolve_path(path: str | Path) -> Path:
    """An existing file for ``path``: absolute, else relative to the cwd, the repo root, the package."""
    p = Path(path).expanduser()
    if p.is_absolute():
        return p
    for base in (Path.cwd(), REPO_ROOT, PACKAGE_DIR):
        if (base / p).is_file():
            return base / p
    return p


def read_rate_table(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(altitude m, climb m/s, sink m/s), sorted by altitude, from a CSV (module docstring)."""
    import pandas as pd

    file = resolve_path(path)
    key = "scenario.actuator.path"
    if not file.is_file():
        raise ActuatorError(
            f"{key}={str(path)!r}: no such file (give an absolute path or one relative to the "
            f"repository root, e.g. {DEFAULT_TABLE})"
        )
    try:
        df = pd.read_csv(file, comment="#")
    except Exception as exc:
        raise ActuatorError(f"{key}={str(file)!r}: not a readable CSV ({exc})") from exc
    missing = [c for c in ("altitude_km", "climb_mps", "sink_mps") if c not in df.columns]
    if missing:
        raise ActuatorError(
            f"{key}={str(file)!r}: missing column(s) {', '.join(missing)} "
            f"(needs altitude_km, climb_mps, sink_mps; has {', '.join(map(str, df.columns))})"
        )
    try:
        arr = df[["altitude_km", "climb_mps", "sink_mps"]].to_numpy(float)
    except ValueError as exc:
        raise ActuatorError(f"{key}={str(file)!r}: non-numeric altitude_km/climb_mps/sink_mps ({exc})") from exc
    if arr.shape[0] < 1 or not np.all(np.isfinite(arr)):
        raise ActuatorError(f"{key}={str(file)!r}: needs >= 1 row of finite altitude_km, climb_mps, sink_mps")
    if np.any(arr[:, 1:] < 0):
        raise ActuatorError(f"{key}={str(file)!r}: climb_mps and sink_mps must be >= 0 (sink is a magnitude)")
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise ActuatorError(f"{key}={str(file)!r}: altitude_km values must be distinct")
    return arr[:, 0] * KM, arr[:, 1], arr[:, 2]


class RateTable(_Base):
    """Climb/sink limits interpolated in altitude from a CSV table (module docstring)."""

    def __init__(
        self, path: str = DEFAULT_TABLE, discrete: bool = False, scale: float = 1.0, tolerance_km: float = 0.0
    ) -> None:
        if isinstance(scale, bool) or not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
            raise ActuatorError(f"scenario.actuator.scale={scale!r}: must be a positive number")
        if not (isinstance(tolerance_km, (int, float)) and tolerance_km >= 0):
            raise ActuatorError(f"scenario.actuator.tolerance_km={tolerance_km!r}: must be a number >= 0")
        self.path = str(path)
        self.discrete = bool(discrete)
        self.scale = float(scale)
        self.tolerance_km = float(tolerance_km)
        self.file_ = resolve_path(path)
        self.z_, climb, sink = read_rate_table(path)
        self.climb_, self.sink_ = self.scale * climb, self.scale * sink
        self.u_max = float(max(self.climb_.max(), self.sink_.max()))
        if not self.u_max > 0:
            raise ActuatorError(f"scenario.actuator.path={self.path!r}: all rates are zero")

    @property
    def altitude_range(self) -> tuple[float, float]:
        return float(self.z_[0]), float(self.z_[-1])

    def bounds(self, z) -> tuple[np.ndarray, np.ndarray]:
        z = np.asarray(z, float)
        return -np.interp(z, self.z_, self.sink_), np.interp(z, self.z_, self.climb_)

    def check_band(self, z_lo: float, z_hi: float) -> None:
        lo, hi = self.altitude_range
        tol = self.tolerance_km * KM + 1e-6
        if z_lo < lo - tol or z_hi > hi + tol:
            raise ActuatorError(
                f"scenario.actuator.path={str(self.file_)!r}: the rate table covers altitudes "
                f"[{lo / KM:g}, {hi / KM:g}] km, not the scenario's altitude band [{z_lo / KM:g}, {z_hi / KM:g}] km; "
                f"set scenario.alt_min_km/alt_max_km inside the table (and start_alt_km), or give a table "
                f"that covers the band"
            )

    def __repr__(self) -> str:
        return f"RateTable(path={self.path!r}, discrete={self.discrete}, scale={self.scale:g})"


def as_actuator(actuator, u_max_mps: float):
    """The actuator to use: ``actuator`` itself, or ``Symmetric(u_max_mps)`` for None."""
    return Symmetric(u_max_mps) if actuator is None else actuator
