# Local parallel jobs for multirun sweeps (hydra-joblib-launcher): one process per job.
#   python -m cbh_exu -m hydra/launcher=local task=size eps=0.8,0.9,1.0,1.1,1.2
defaults:
  - joblib
  - _self_
n_jobs: -1          # all cores
backend: loky       # processes (spawned, like the sweeps' pool, cbh_exu.studies.pool)
prefer: processes
verbose: 0
