# Local parallel sweep jobs in joblib (loky) worker processes:
#   python -m furniseg -m +energy=cover,full depth=on,off hydra/launcher=joblib hydra.launcher.n_jobs=2 n_jobs=1
# This file shadows the plugin's own `joblib` schema (hydra-joblib-launcher), so it lists
# every field. n_jobs defaults to 2, not -1 (all cores): each run uses the run's own
# `n_jobs` workers (default: all cores; give the jobs n_jobs=1 so they do not compete), and
# the MLflow store is shared by all jobs.
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
