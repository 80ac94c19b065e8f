# Multirun jobs on Ray (hydra-ray-launcher). Without an address Ray starts a local instance;
# give a running cluster's address to scale out:
#   python -m cbh_exu -m hydra/launcher=ray_local task=size eps=0.8,0.9,1.0
#   python -m cbh_exu -m hydra/launcher=ray_local hydra.launcher.ray.init.address=HOST:6379 ...
# Keys that ray.init takes but this file does not list need a '+':
#   +hydra.launcher.ray.init._temp_dir=/scratch/ray  +hydra.launcher.ray.init.num_cpus=8
defaults:
  - ray
  - _self_
ray:
  init:
    address: null
    include_dashboard: false
  remote:
    num_cpus: 1     # one simulation per job
