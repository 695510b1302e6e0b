# @package _global_
# romexp's navigator for the Balloon Learning Environment (romexp-ble; docs/ble.md):
#   romexp-ble --seeds 1000-1049 --workers 2 --out outputs/ble/ble.json
# a three-action superpressure balloon steered by pressure (romexp.agent.PressureNavigator):
# one backward DP over the whole 48-h episode on the forecast at reset, then every replan_min a
# DP over horizon_h on the forecast corrected by a GP of the measured forecast error (the
# balloon's own drift; BLE's WindGP kernel), with the episode's value as terminal cost, and every 3-min act the best
# action one stage ahead from the exact state. Rates by pressure x sun (BLE's measured table).
# `navigator.correction=null` flies the raw forecast (the same DP without estimation).
navigator:
  _target_: romexp.agent.PressureNavigator
  rates:
    _target_: romexp.sim.sun.PressureRates
    path: null
    scale: 1.0
  correction:  # BLE's own WindGP model of the forecast error (env/wind_gp.py): Matern 1/2, its scales
    _target_: romexp.estimators.error_gp.ErrorGP
    kernel: exponential
    length_scale_km: 357.0
    length_scale_pa: 326.0
    time_scale_h: 9.6
    signal_std_mps: 3.6
    noise_std_mps: 0.2236  # BLE's alpha = 0.05 m^2/s^2
    window_h: 12.0
    max_points: 160
  grid_km: 10.0
  half_width_km: 400.0
  n_levels: 25
  p_top_pa: 5500.0
  stage_min: 15.0
  horizon_h: 6.0
  replan_min: 30.0
  radius_km: 50.0
  shaping: 0.02
  return_speed_mps: 5.0
  ceiling_init_pa: null
  coarse: 5
  coarse_time_min: 60.0
  spread: 4
