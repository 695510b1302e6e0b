# @package _global_
# Navigation benchmark on the realistic strato set (issue 10 part 7): one run per test episode,
#   romexp -m experiment=strato_48h data.test_episode=10,11,12,13,14,15,16,17,18,19
#   python benchmarks/navigation.py          # the planner x estimator matrix, mean +- SEM tables
# - an episode's whole span, 47 h (48 hourly snapshots) at 10-min steps; training episodes 0-9;
# - the station (50 km) at the domain centre, the start INSIDE it: uniform in a 25 km disc around
#   the target, drawn from `seed` (the benchmark gives episode k seed k: varied starts, the same
#   start for every planner/estimator of an episode);
# - the superpressure balloon's climb/sink table (scenario/actuator=rate_table), CONTINUOUS: at
#   10-min steps a pump/vent duty cycle within the step gives any mean speed in [-sink(z), climb(z)],
#   and the SQP needs a continuous input; the band 15-19.6 km lies inside the table (14.89-19.69);
# - the agent is the only sensor (n_sensors=0): what a real balloon has;
# - flow model forecast + stationary error modes (forecast_pod_stationary), EKF, and the forward DP
#   (planner=dp_forward: 12 h, quadratic cost), chosen leave-one-episode-out on episodes 0-9
#   (benchmarks/results/strato_48h.md).
defaults:
  - override /data: strato
  - override /flow_model: forecast_pod_stationary
  - override /estimator: ekf
  - override /planner: dp_forward
  - override /scenario/actuator: rate_table

data:
  train_episodes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  test_episode: 10

scenario:
  duration_h: 47.0
  dt_min: 10.0
  radius_km: 50.0
  target_km: [0.0, 0.0]
  start_km: null
  start_random_km: 25.0
  start_seed: ${seed}
  start_alt_km: 17.0
  alt_min_km: 15.0
  alt_max_km: 19.6
  n_sensors: 0
  agent_is_sensor: true

figures: null     # the per-run figures and skill: on for a single run, off in a sweep (config.yaml)
skill:
  enabled: null
