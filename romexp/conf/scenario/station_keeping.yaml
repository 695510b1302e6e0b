# Station keeping within radius_km of the target for duration_h (BLE-style), paper Sec. IV.
defaults:
  - actuator: symmetric     # scenario/actuator=rate_table | rate_table_discrete | symmetric_discrete
  - _self_

_target_: romexp.sim.scenario.Scenario
duration_h: 24.0
dt_min: 10.0
radius_km: 50.0
u_max_mps: 1.0              # the symmetric actuator's bound (unused by a rate table)
start_km: null              # [x_km, y_km] east/north of the domain centre; null = (-0.3 hx, +0.2 hy)
                            # with hx, hy the data's half-widths: (-150, 100) km on the built-in +-500 km box
start_alt_km: 22.0
start_random_km: null       # a radius (km): start drawn uniformly in that disc around the target (start_km null)
start_seed: 0               # ... from this seed (experiment=strato_48h: the run's seed)
target_km: [0.0, 0.0]
alt_min_km: null            # null = the data's altitude range
alt_max_km: null
n_sensors: 7                # fixed sensors, laid out over the domain when sensors_km is null
sensors_km: null            # or [[x_km, y_km, alt_km], ...]
agent_is_sensor: true       # the agent is a mobile sensor (8 sensors with the 7 fixed ones)
noise_mps: 0.5              # sensor noise std
substeps: 2                 # RK4 substeps of the true-wind advection per dt
advect_vertical: false      # true: the true vertical wind also moves the agent
