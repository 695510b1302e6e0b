# The cost that scores what TWR50 scores: the time outside the station radius (see quadratic.yaml).
defaults:
  - quadratic
  - _self_

kind: twr
