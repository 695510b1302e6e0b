"""romexp as a navigator inside another simulator (``romexp.agent.navigator`` states the units).

nav = Navigator(flow_model, estimator, planner, dt_s=600.0).fit(train)   # or Navigator.from_config([...])
nav.reset(forecast, station=(0.0, 0.0), alt_limits=(15e3, 20e3))
cmd = nav.act(t, (x, y, alt), (u_measured, v_measured))                 # cmd.u_mps, cmd.index
nav.actuator_limits(alt, "hPa/min"); nav.duty(cmd.u_mps, alt)           # rates; (action, fraction)

A three-action balloon steered by pressure (BLE, real superpressure balloons):
nav = PressureNavigator(correction=ErrorGP()); nav.reset(forecast, lat, lon, start, duration_s, p_floor_pa)
nav.observe(t_meas, (x, y, p), (u, v)); cmd = nav.act(t, (x, y, p))                 # cmd.action 0/1/2
nav = DutyCycleNavigator(Navigator(...))    # a Navigator behind that interface: speeds as duty cycles
"""

from romexp.agent.duty_cycle import DutyCommand, DutyCycleNavigator
from romexp.agent.forecast import ForecastError, prepare_forecast
from romexp.agent.navigator import ActuatorLimits, Command, Duty, Navigator, NavigatorError
from romexp.agent.pressure import PressureCommand, PressureNavigator, PressureNavigatorError, forecast_from_grid

__all__ = [
    "ActuatorLimits",
    "Command",
    "Duty",
    "DutyCommand",
    "DutyCycleNavigator",
    "ForecastError",
    "Navigator",
    "NavigatorError",
    "PressureCommand",
    "PressureNavigator",
    "PressureNavigatorError",
    "forecast_from_grid",
    "prepare_forecast",
]
