# @package _global_
# strato matrix configuration 'fdp_ekf' (benchmarks/navigation.py MATRIX): the preset as is
benchmark:
  config: fdp_ekf
