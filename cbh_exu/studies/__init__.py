"""Studies: many simulations of one question (sweeps, optimize, searches), results and workers.

The layer above the physics (issue 11's ``studies/``): it plans points, runs them on worker
processes and keeps what they return; the physics below knows nothing of files or processes.

- :mod:`cbh_exu.studies.store` -- the results store of a run folder (SQLite, ``results.csv`` its
  export): nothing lost with several writers, nothing mixed from another config;
- :mod:`cbh_exu.studies.pool` -- the worker pool (spawned processes that end with their parent)
  and the signal handling of the parent (SIGTERM ends a study like Ctrl-C).
- ``task=search`` (Optuna): :mod:`~cbh_exu.studies.search` (the study loop, outputs),
  :mod:`~cbh_exu.studies.study` (storage, sampler, budget, stale trials),
  :mod:`~cbh_exu.studies.space` (the box of parameters), :mod:`~cbh_exu.studies.constraints`
  (feasibility: stress, gait; the score), :mod:`~cbh_exu.studies.evaluation` (one design, plain
  or robust over K phases), :mod:`~cbh_exu.studies.trials` (``trials.csv``),
  :mod:`~cbh_exu.studies.search_plots`;
- ``task=compare_methods``: :mod:`~cbh_exu.studies.compare`; ``task=sensitivity`` and
  ``task=gait_map`` (SALib): :mod:`~cbh_exu.studies.sensitivity`;
- ``task=robustness``: :mod:`~cbh_exu.studies.robustness`; continuation sweeps:
  :mod:`~cbh_exu.studies.continuation`.

The sweep and the optimize procedure are still in :mod:`cbh_exu.sweep`.
"""
