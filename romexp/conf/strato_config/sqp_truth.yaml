# @package _global_
# strato matrix configuration 'sqp_truth' (benchmarks/navigation.py MATRIX): planner=oracle
defaults:
  - override /planner: oracle
benchmark:
  config: sqp_truth
