# @package _global_
# strato matrix configuration 'dp_ekf' (benchmarks/navigation.py MATRIX): the backward DP with experiment/dp12_twr.yaml's settings
defaults:
  - override /planner: dp
  - override /planner/cost: twr
planner:
  horizon_h: 12.0
benchmark:
  config: dp_ekf
