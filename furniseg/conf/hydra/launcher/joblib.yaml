# Local parallel sweep jobs in joblib (loky) worker processes:
#   python -m furniseg -m +energy=cover,full depth=on,off hydra/launcher=joblib hydra.launcher.n_jobs=2
# This file shadows the plugin's own `joblib` schema (hydra-joblib-launcher), so it lists
# every field. n_jobs (jobs at once) defaults to 2, not -1 (all cores); a job's own
# `n_jobs=-1` is its share of the cores, cores / jobs at once (docs/experiments.md), and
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
