# @package _global_
# strato matrix configuration 'hold' (benchmarks/navigation.py MATRIX): planner=hold
defaults:
  - override /planner: hold
benchmark:
  config: hold
