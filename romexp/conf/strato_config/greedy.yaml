# @package _global_
# strato matrix configuration 'greedy' (benchmarks/navigation.py MATRIX): planner=greedy
defaults:
  - override /planner: greedy
benchmark:
  config: greedy
