# @package _global_
# romexp's SQP MPC (planner=sqp, the seed paper's) on the raw forecast, flown as a three-action
# balloon (romexp.agent.DutyCycleNavigator; docs/ble.md):
#   romexp-ble --seeds 1000-1049 --agents romexp --label sqp --out outputs/ble/sqp.json experiment=ble_sqp
# romexp.agent.Navigator with the forecast alone (flow_model=forecast, fitted at each reset on the
# episode's forecast: its grid only), no estimation (estimator=open_loop), the SQP over 6 h at
# 12-min commands (4 BLE steps: the planned speed as a duty cycle, the action for round(4 x
# fraction) steps, then stay) and the altitude-only climb/sink table (scenario/actuator=rate_table).
defaults:
  - /flow_model@navigator.navigator.flow_model: forecast
  - /estimator@navigator.navigator.estimator: open_loop
  - /planner@navigator.navigator.planner: sqp
  - /scenario/actuator@navigator.navigator.actuator: rate_table

navigator:
  _target_: romexp.agent.duty_cycle.DutyCycleNavigator
  step_s: 180.0
  fit_on_forecast: true
  navigator:
    _target_: romexp.agent.Navigator
    dt_s: 720.0
    radius_km: 50.0
    noise_mps: 0.2236
    position_units: m
    altitude: hPa
    planner:
      multistart_every: 5   # cold starts hourly at 12-min commands
