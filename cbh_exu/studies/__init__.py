"""Studies: many simulations of one question (sweeps, optimize, searches), results and workers.

The layer above the physics (issue 11's ``studies/``): it plans points, runs them on worker
processes and keeps what they return; the physics below knows nothing of files or processes.

- :mod:`cbh_exu.studies.store` -- the results store of a run folder (SQLite, ``results.csv`` its
  export): nothing lost with several writers, nothing mixed from another config;
- :mod:`cbh_exu.studies.pool` -- the worker pool (spawned processes that end with their parent)
  and the signal handling of the parent (SIGTERM ends a study like Ctrl-C).

The sweep and the optimize procedure are still in :mod:`cbh_exu.sweep`.
"""
