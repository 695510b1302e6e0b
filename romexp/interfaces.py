"""The small typed interfaces of romexp's roles, and the records they exchange.

A run composes one of each role:
- ``FlowSource`` (romexp.data): ``load() -> FlowData`` (train and test datasets).
- ``FlowModel`` (romexp.rom): ``fit(train)`` builds a modal basis and the reduced dynamics
  da/dt = b + L a + Q(a, a); then ``step``/``step_jacobian``/``forecast`` over a step dt (s).
- ``Estimator`` (romexp.estimators): ``reset(model, a0, P0, dt)`` then ``step(obs) -> a_hat``.
- ``Planner`` (romexp.planners): ``setup(context)`` once per run, then
  ``plan(x0, t, coeffs) -> PlanResult`` at every sampling instant.
- ``ThreeActionNavigator`` (romexp.agent): a navigator for a down/stay/up balloon steered by
  pressure (``PressureNavigator``, ``DutyCycleNavigator``), as ``romexp-ble`` drives it.
Units are SI (``romexp.conventions``).

Forecast-anchored flow models (``romexp.rom.anchored``) set ``anchored = True``: their basis
and state describe the forecast ERROR (truth - forecast), the closed loop feeds the estimator
error measurements, and the planner's ``PlanningContext.basis`` is then the planning basis
(forecast modes of the test span + error modes, ``romexp.rom.planning_basis``) with ``coeffs``
= [forecast coefficients, error forecast] per horizon step. Optional statistics of a fitted
model: ``coeff_cov_`` (r, r) and ``residual_cov(dt) -> (r, r)`` in m2 s-2 (P0 and Q).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from romexp.conventions import HOUR
from romexp.errors import ScenarioError

if TYPE_CHECKING:
    import datetime as dt

    import xarray as xr

    from romexp.data.contract import FlowData
    from romexp.rom.basis import ModalBasis
    from romexp.rom.planning_basis import PlanningBasis


@runtime_checkable
class FlowSource(Protocol):
    """Anything that delivers a ``FlowData`` (train and test spans) obeying the dataset
    contract of ``romexp.data.contract``."""

    def load(self) -> FlowData: ...


@runtime_checkable
class FlowModel(Protocol):
    """A reduced-order wind model on a modal basis (coefficients ``a`` in m/s).

    Optional: ``anchored`` (bool, default False: the model adds to a forecast in the data and
    needs one), ``coeff_cov_`` and ``residual_cov(dt)`` (module docstring)."""

    basis_: ModalBasis

    def fit(self, train: xr.Dataset) -> FlowModel: ...

    def rhs(self, a: np.ndarray) -> np.ndarray:
        """da/dt (m s-2) at ``a`` (r,)."""

    def rhs_jacobian(self, a: np.ndarray) -> np.ndarray:
        """d rhs / d a (1/s), (r, r)."""

    def step(self, a: np.ndarray, dt: float) -> np.ndarray:
        """The discrete map f_d: a(t + dt) from a(t)."""

    def step_jacobian(self, a: np.ndarray, dt: float) -> np.ndarray:
        """d f_d / d a, (r, r)."""

    def forecast(self, a0: np.ndarray, dt: float, n: int) -> np.ndarray:
        """(n + 1, r): a0 and n steps of f_d."""


class AnchoredFlowModel(FlowModel, Protocol):
    """A forecast-anchored ``FlowModel`` (``anchored = True``; module docstring): its basis is the
    forecast error's, and the planner plans on ``planning_basis(test)``."""

    anchored: bool

    def planning_basis(self, test: xr.Dataset) -> PlanningBasis:
        """Forecast modes of ``test`` + the error modes (``romexp.rom.planning_basis``)."""


@dataclass(frozen=True)
class Observation:
    """Sensor data at one sampling instant.

    ``y`` (2p,) is the measured horizontal wind minus the basis mean at the p sensor
    positions (rows u1, v1, u2, v2, ...), ``C`` (2p, r) the modes there, so y = C a + noise.
    ``truth_coeffs`` is the projection of the true field on the modes, given only to
    estimators that declare ``uses_truth = True`` (the oracle ceiling).
    """

    t: float
    positions: np.ndarray
    y: np.ndarray
    C: np.ndarray
    noise_std: float
    truth_coeffs: np.ndarray | None = None


@runtime_checkable
class Estimator(Protocol):
    """Recursive estimate of the modal coefficients from sensor data."""

    uses_truth: bool

    def reset(self, model: FlowModel, a0: np.ndarray, P0: np.ndarray, dt: float) -> None: ...

    def step(self, obs: Observation) -> np.ndarray:
        """Propagate one step dt with the model, assimilate ``obs``, return a_hat (r,)."""


@dataclass(frozen=True)
class PlanningContext:
    """What a planner may build on, once per run.

    ``dt`` is the sampling step (s) and ``n_steps`` the horizon N; positions are (x, y, z) in
    m; ``truth`` is the held-out test dataset, given only to a planner whose ``uses_truth`` is true
    (``planner.wind=truth``, ``romexp.planners.truth``); ``t0`` (s)
    the time of the loop's step 0 (the test span's first time): plan(t) is called at
    t = t0 + k dt. ``basis`` is what ``coeffs`` are on: the model's basis, or for an anchored
    model the planning basis (mean + modes @ coeffs is the predicted wind; not orthonormal).
    ``actuator`` (``romexp.sim.actuator``): the altitude-dependent speed limits
    ``bounds(z) -> (u_lo, u_hi)``, ``apply``, ``commands`` and ``discrete``; ``None`` means the
    symmetric |u| <= u_max. ``u_max`` is the largest speed either way (the normaliser of u).
    """

    basis: ModalBasis
    dt: float
    n_steps: int
    target: np.ndarray
    z_min: float
    z_max: float
    u_max: float
    radius: float
    truth: Any = None
    t0: float = 0.0
    actuator: Any = None


@dataclass
class PlanResult:
    """A plan: inputs u (N,) in m/s, predicted positions x (N + 1, 3) in m."""

    u: np.ndarray
    x: np.ndarray
    success: bool = True
    solve_time_s: float = 0.0
    iterations: int = 0
    cost: float = float("nan")
    message: str = ""
    info: dict = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    """Receding-horizon planner of the vertical speed. Its horizon in steps N is the planner's:
    romexp asks ``planner_steps`` (below) (the planner's ``horizon_steps(dt)``
    when it has one, as romexp's planners do; else N = horizon_h / dt) and passes it as
    ``context.n_steps``."""

    horizon_h: float

    def setup(self, context: PlanningContext) -> None: ...

    def plan(self, x0: np.ndarray, t: float, coeffs: np.ndarray) -> PlanResult:
        """Plan from position ``x0`` at time ``t`` (s) given forecast ``coeffs`` (N + 1, r) on
        ``context.basis`` (row i at t + i dt)."""


def horizon_steps(horizon_h: float, dt: float, dt_key: str = "scenario.dt_min") -> int:
    """N = horizon_h / dt for a horizon (h) at the sampling step ``dt`` (s): a positive whole
    multiple of dt, else a ``ScenarioError`` naming ``planner.horizon_h`` and ``dt_key``."""
    n = float(horizon_h) * HOUR / float(dt)
    if not (float(horizon_h) > 0 and abs(n - round(n)) < 1e-6):
        raise ScenarioError(
            f"planner.horizon_h={horizon_h!r} must be a positive whole multiple of "
            f"{dt_key}={float(dt) / 60.0:g} min ({float(dt) / HOUR:g} h)"
        )
    return int(round(n))


def planner_steps(planner, dt: float, dt_key: str = "scenario.dt_min") -> int:
    """N of ``planner`` at the sampling step ``dt`` (s): its own ``horizon_steps`` when it has one,
    else the same rule on its ``horizon_h``. ``dt_key`` names dt in the error (``dt_s`` for the agent)."""
    own = getattr(planner, "horizon_steps", None)
    return int(own(dt, dt_key)) if callable(own) else horizon_steps(planner.horizon_h, dt, dt_key)


class ThreeActionNavigator(Protocol):
    """A navigator for a three-action balloon (0 down, 1 stay, 2 up), positions (x m, y m, p Pa) from
    the station, t in s since the episode's start (``romexp.agent.pressure``)."""

    correction: Any  # the forecast correction (None: the raw forecast); a ceiling run sets it to None
    ceiling: float  # the least pressure it assumes reachable (Pa)
    reset_time_s_: float
    n_replans_: int

    def reset(
        self, forecast: xr.Dataset, lat_deg: float, lon_deg: float, start: dt.datetime, duration_s: float,
        p_floor_pa: float,
    ) -> Any: ...  # fmt: skip

    def observe(self, t: float, position, wind) -> None: ...

    def act(self, t: float, position, measured_wind=None) -> Any:
        """The decision for the next step; its ``action`` is 0, 1 or 2."""
