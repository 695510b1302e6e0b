# @package _global_
# The paper's ERA5 experiment (Sec. IV-B): a 2 x 2 degree box centred on 49 N, 81 W
# (about 146 km x 222 km), pressure levels 125 to 10 hPa (about 15 to 31 km), hourly snapshots
# of the downloaded days (the paper: 36 random days over 6 months, mean removed by the POD),
# the last day held out as the test day; 7 fixed sensors + the agent = 8 sensors,
# a 50 km station, 24 h at 10 min sampling.
#   romexp-era5 --days random:36:2023-01-01:2023-06-30 --out data/era5
#   romexp experiment=paper_era5 data.paths='data/era5/*.nc'
defaults:
  - override /data: era5

data:
  area: [50.0, -82.0, 48.0, -80.0]               # [N, W, S, E]
  levels_hpa: [10, 20, 30, 50, 70, 100, 125]     # the ERA5 levels in [10, 125] hPa

scenario:
  duration_h: 24.0
  dt_min: 10.0
  radius_km: 50.0
  target_km: [0.0, 0.0]          # the box centre (49 N, 81 W)
  # 60 km from the target, outside the 50 km station and inside the box (|x| < 73 km)
  start_km: [-45.0, 40.0]
  start_alt_km: 22.0
  n_sensors: 7
  sensors_km: null               # laid out over the box: centre + a ring at half the half-widths
  agent_is_sensor: true          # 7 fixed + the agent = 8 sensors
