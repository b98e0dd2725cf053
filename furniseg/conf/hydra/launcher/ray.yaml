# Sweep jobs as Ray tasks (extra [ray]: hydra-ray-launcher, ray). A local Ray is started
# when ray.init.address is null; to use a running cluster:
#   ray start --head                    # on the head node, once
#   python -m furniseg -m +energy=cover,full hydra/launcher=ray \
#       hydra.launcher.ray.init.address=auto tracking=server tracking.uri=http://HOST:5000
# ray.remote sets each task's resources (num_cpus: 1 runs one job per core).
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null
    num_cpus: null          # local Ray: how many cores it may use (null = all)
    include_dashboard: false
  remote:
    num_cpus: 1
