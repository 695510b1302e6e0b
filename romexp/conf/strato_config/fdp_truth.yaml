# @package _global_
# strato matrix configuration 'fdp_truth' (benchmarks/navigation.py MATRIX): planner=dp_forward planner.wind=truth
defaults:
  - override /planner: dp_forward
planner:
  wind: truth
benchmark:
  config: fdp_truth
