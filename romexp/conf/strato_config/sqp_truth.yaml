# @package _global_
# strato matrix configuration 'sqp_truth' (benchmarks/navigation.py MATRIX): planner=sqp planner.wind=truth
defaults:
  - override /planner: sqp
planner:
  wind: truth
benchmark:
  config: sqp_truth
