# @package _global_
# strato matrix configuration 'sqp_forecast_x3' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6 flow_model=forecast data.error_scale=3
defaults:
  - override /planner: sqp
  - override /flow_model: forecast
planner:
  horizon_h: 6
data:
  error_scale: 3
benchmark:
  config: sqp_forecast_x3
