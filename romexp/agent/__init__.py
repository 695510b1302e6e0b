"""romexp as a navigator inside another simulator (``romexp.agent.navigator`` states the units).

nav = Navigator(flow_model, estimator, planner, dt_s=600.0).fit(train)   # or Navigator.from_config([...])
nav.reset(forecast, station=(0.0, 0.0), alt_limits=(15e3, 20e3))
cmd = nav.act(t, (x, y, alt), (u_measured, v_measured))                 # cmd.u_mps, cmd.index
"""

from romexp.agent.forecast import ForecastError, prepare_forecast
from romexp.agent.navigator import Command, Navigator, NavigatorError

__all__ = ["Command", "ForecastError", "Navigator", "NavigatorError", "prepare_forecast"]
