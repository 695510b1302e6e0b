# @package _global_
# strato matrix configuration 'fdp_forecast_x3' (benchmarks/navigation.py MATRIX): flow_model=forecast data.error_scale=3
defaults:
  - override /flow_model: forecast
data:
  error_scale: 3
benchmark:
  config: fdp_forecast_x3
