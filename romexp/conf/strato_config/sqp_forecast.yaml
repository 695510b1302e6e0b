# @package _global_
# strato matrix configuration 'sqp_forecast' (benchmarks/navigation.py MATRIX): planner=sqp planner.horizon_h=6 flow_model=forecast
defaults:
  - override /planner: sqp
  - override /flow_model: forecast
planner:
  horizon_h: 6
benchmark:
  config: sqp_forecast
