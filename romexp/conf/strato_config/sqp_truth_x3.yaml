# @package _global_
# strato matrix configuration 'sqp_truth_x3' (benchmarks/navigation.py MATRIX): planner=sqp planner.wind=truth data.error_scale=3
defaults:
  - override /planner: sqp
planner:
  wind: truth
data:
  error_scale: 3
benchmark:
  config: sqp_truth_x3
