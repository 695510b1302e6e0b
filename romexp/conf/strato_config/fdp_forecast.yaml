# @package _global_
# strato matrix configuration 'fdp_forecast' (benchmarks/navigation.py MATRIX): flow_model=forecast
defaults:
  - override /flow_model: forecast
benchmark:
  config: fdp_forecast
