# @package _global_
# strato matrix configuration 'fdp_gp' (benchmarks/navigation.py MATRIX): estimator=gp
defaults:
  - override /estimator: gp
benchmark:
  config: fdp_gp
