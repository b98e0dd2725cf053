# One SLURM job per sweep job, submitted as a job array (extra [slurm]). From a login node:
#   pip install -e '.[slurm]'
#   python -m furniseg -m +experiment=energy_ablation hydra/launcher=submitit_slurm \
#       hydra.launcher.partition=PARTITION hydra.launcher.timeout_min=120 \
#       tracking=server tracking.uri=http://HOST:5000
# The launching process waits for the array and ends the sweep's parent run. Use a
# tracking server (tracking=server): a sqlite file on a network file system is not safe
# for writers on several nodes.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60
cpus_per_task: 2
gpus_per_node: null
tasks_per_node: 1
mem_gb: 8
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 256
setup: null
