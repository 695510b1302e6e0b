# @package _global_
# strato matrix configuration 'dp_truth' (benchmarks/navigation.py MATRIX): planner=dp_oracle
defaults:
  - override /planner: dp_oracle
benchmark:
  config: dp_truth
