# The rate table's balloon flown as BLE's balloons are: {down, stay, up} for a whole step
# (see rate_table.yaml for the table and the altitude band it needs).
_target_: romexp.sim.actuator.RateTable
path: romexp/data/actuator_rates.csv
discrete: true
scale: 1.0
tolerance_km: 0.0
