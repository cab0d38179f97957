# Ray launcher (needs `pip install hydra-ray-launcher`, which brings Ray). Jobs run as Ray tasks on
# the cluster that `ray.init` reaches: set hydra.launcher.ray.init.address=<head>:6379 for a
# running cluster, or leave it null for a local Ray instance.
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null
  remote:
    num_cpus: 1
    num_gpus: 0
