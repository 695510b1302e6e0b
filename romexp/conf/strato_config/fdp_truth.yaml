# @package _global_
# strato matrix configuration 'fdp_truth' (benchmarks/navigation.py MATRIX): planner=dp_forward_oracle
defaults:
  - override /planner: dp_forward_oracle
benchmark:
  config: fdp_truth
