# Where romexp reads and writes (docs/paths.md); override any root, e.g. paths.output_dir=/scratch/romexp.
# Data sets you bring (the strato set is ${paths.data_dir}/strato): $ROMEXP_DATA_DIR, else the user
# data directory (~/.local/share/romexp on Linux).
data_dir: ${romexp.data_dir:}
# Data romexp generates once and reuses (the built-in Navier-Stokes sets): $ROMEXP_CACHE_DIR, else
# the user cache directory (~/.cache/romexp on Linux), shared by every working directory.
cache_dir: ${romexp.cache_dir:}
# Runs (runs/<date>/<time>), sweeps (multirun/...) and the MLflow store (mlflow.db, mlartifacts):
# $ROMEXP_OUTPUT_DIR, else outputs/ under the directory romexp is started from.
output_dir: ${oc.env:ROMEXP_OUTPUT_DIR,outputs}
