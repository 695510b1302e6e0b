# A superpressure balloon's climb/sink limits by altitude (romexp.sim.actuator.RateTable):
# linear in altitude between the table's rows, held at the end rows outside. The shipped table
# (a copy of the shared strato/actuator_rates.csv) covers 14.89-19.69 km: the scenario's band
# must lie inside it, e.g. on the built-in data (15-28.75 km)
#   romexp scenario/actuator=rate_table scenario.alt_min_km=15 scenario.alt_max_km=19.5 scenario.start_alt_km=17
_target_: romexp.sim.actuator.RateTable
path: romexp/data/actuator_rates.csv   # absolute, or relative to the cwd / the repository root
discrete: false             # true: {down, stay, up} = {-sink(z), 0, climb(z)} for a whole step
scale: 1.0                  # multiplies both rates
tolerance_km: 0.0           # how far the band may extend past the table's ends (held rates there)
