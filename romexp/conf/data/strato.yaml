# The realistic stratospheric set: 20 episodes of 48 h, forecast/truth pairs (romexp.data.strato;
# README in the data directory). Training on several episodes (one segment each), testing on one:
#   romexp data=strato scenario.start_alt_km=17 scenario.duration_h=47   # train 0-9, test on 10
# (the levels span about 14-20.6 km: the default start at 22 km is refused by the altitude check)
#   romexp -m data=strato scenario.start_alt_km=17 data.test_episode=10,11,12,13,14,15,16,17,18,19
_target_: romexp.data.strato.StratoSource
# the data directory: $ROMEXP_STRATO_DIR, else ${paths.data_dir}/strato (~/.local/share/romexp/strato;
# docs/paths.md); data.dir=/path/to/strato for another one
dir: ${oc.env:ROMEXP_STRATO_DIR,'${paths.data_dir}/strato'}
train_episodes: null    # dates 'YYYY-MM-DD' or indices 0..19; null = the first 10
test_episode: 10        # a date or an index (one whole episode, time 0 at its 00 UTC)
area: null
levels_hpa: null
hours: null
eddy_viscosity_m2ps: [5.0e3, 5.0e3, 1.0]
vertical_wind: true     # the files carry no w: u and v only
check_radius_km: ${scenario.radius_km}
check_altitudes_km:   # by key, so that an error names scenario.start_alt_km
  alt_min_km: ${scenario.alt_min_km}
  alt_max_km: ${scenario.alt_max_km}
  start_alt_km: ${scenario.start_alt_km}
check_duration_h: ${scenario.duration_h}
error_scale: 1.0        # sensitivity to forecast quality: truth := forecast + error_scale (truth - forecast)
