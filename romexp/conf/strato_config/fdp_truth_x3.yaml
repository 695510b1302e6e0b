# @package _global_
# strato matrix configuration 'fdp_truth_x3' (benchmarks/navigation.py MATRIX): planner=dp_forward planner.wind=truth data.error_scale=3
defaults:
  - override /planner: dp_forward
planner:
  wind: truth
data:
  error_scale: 3
benchmark:
  config: fdp_truth_x3
