# Multirun jobs as Slurm jobs (hydra-submitit-launcher); one simulation per job.
#   python -m cbh_exu -m hydra/launcher=slurm hydra.launcher.partition=NAME task=size eps=0.8,0.9,1.0
# Logs and pickles go to the sweep folder's .submitit/.
defaults:
  - submitit_slurm
  - _self_
timeout_min: 30
cpus_per_task: 1
tasks_per_node: 1
nodes: 1
mem_gb: 2
array_parallelism: 64
partition: null
