# The seed paper's actuation: |u| <= u_max at every altitude, any speed in between.
_target_: romexp.sim.actuator.Symmetric
u_max_mps: ${..u_max_mps}   # = scenario.u_max_mps
discrete: false             # true: only {-u_max, 0, +u_max} for a whole step
