"""Studies: many simulations of one or more designs (sweeps, optimization, robustness, search).

Physics lives below (``cbh_exu.simulation``, ``cbh_exu.metrics``); a study turns typed parameters
into many runs and their results, and knows nothing of Hydra (the CLI adapters pass it typed
parameters and plain values).

- :mod:`cbh_exu.studies.store` -- the results store of a run folder (SQLite, ``results.csv`` its
  export): nothing lost with several writers, nothing mixed from another config;
- :mod:`cbh_exu.studies.pool` -- the worker pool (spawned processes that end with their parent)
  and the parent's signals (SIGTERM ends a study like Ctrl-C);
- :mod:`cbh_exu.studies.plots` -- speed versus ε, the best point and the edge of the range;
- :mod:`cbh_exu.studies.robustness`, :mod:`cbh_exu.studies.continuation` -- K rotor phases of
  one design; a frequency sweep carried in one run.

The sweep and the optimize procedure are still in :mod:`cbh_exu.sweep`.
"""
