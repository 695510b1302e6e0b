# ERA5 pressure-level winds from your own files (romexp.data.era5). Get them with
#   romexp-era5 --days random:36:2023-01-01:2023-06-30 --out data/era5
# (needs `pip install 'romexp[era5]'` and CDS credentials), then
#   romexp data=era5 data.paths='data/era5/*.nc'      or the paper's preset:
#   romexp experiment=paper_era5 data.paths='data/era5/*.nc'
_target_: romexp.data.era5.ERA5Source
# REQUIRED: NetCDF files (CDS current or legacy layout; GRIB with cfgrib): a glob, a folder,
# or a list, e.g. data.paths='data/era5/*.nc' or data.paths='[a.nc,b.nc]'.
paths: ???
# A forecast of the same wind (NetCDF/GRIB, the same layouts and grid), paired by valid time:
# each span gets forecast_u, forecast_v[, forecast_w] and its issue time. null = no forecast.
forecast_paths: null
area: null            # [N, W, S, E] degrees to cut; null = the files' whole box
levels_hpa: null      # pressure levels to keep (hPa); null = all levels of the files
train_dates: null     # ['YYYY-MM-DD', ...]; null = every date but the test dates
test_dates: null      # ['YYYY-MM-DD', ...]; null = the last date (the held-out test day)
hours: null           # UTC hours to keep, e.g. [0, 6, 12, 18]; null = all
# Eddy viscosity (m2/s) given to the Galerkin model as the dataset's viscosity_x/y/z:
# horizontal ~ Richardson's 4/3 law at the box scale, vertical ~ stratospheric eddy diffusivity.
eddy_viscosity_m2ps: [5.0e3, 5.0e3, 1.0]
vertical_wind: true   # keep w = -omega R_d T / (p g) when w and t are in the files; false: not even read
steady: false         # true: hold the test span's first snapshot over scenario.duration_h (one analysis time)
# What the scenario needs, checked against the data before the model is fitted:
check_radius_km: ${scenario.radius_km}
check_altitudes_km:   # by key, so that an error names scenario.start_alt_km
  alt_min_km: ${scenario.alt_min_km}
  alt_max_km: ${scenario.alt_max_km}
  start_alt_km: ${scenario.start_alt_km}
check_duration_h: ${scenario.duration_h}
