# The paper's bound as three commands {down, stay, up} = {-u_max, 0, +u_max}, each for a whole step.
_target_: romexp.sim.actuator.Symmetric
u_max_mps: ${..u_max_mps}   # = scenario.u_max_mps
discrete: true
