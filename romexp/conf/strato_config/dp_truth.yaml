# @package _global_
# strato matrix configuration 'dp_truth' (benchmarks/navigation.py MATRIX): the backward DP with experiment/dp12_twr.yaml's settings, in the true wind
defaults:
  - override /planner: dp
  - override /planner/cost: twr
planner:
  horizon_h: 12.0
  wind: truth
benchmark:
  config: dp_truth
