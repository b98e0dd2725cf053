# Each sweep job as a local submitit subprocess (the SLURM code path without a cluster;
# extra [slurm]):
#   python -m furniseg -m +energy=cover,full hydra/launcher=submitit_local
# Logs and pickles go to <sweep dir>/.submitit/<job id>/.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60
cpus_per_task: 1
gpus_per_node: null
tasks_per_node: 1
mem_gb: 4
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
