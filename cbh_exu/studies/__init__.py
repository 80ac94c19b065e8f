"""Studies: many simulations of one or more designs (sweeps, optimization, robustness, search).

Physics lives below (``cbh_exu.simulation.run``, ``cbh_exu.analysis.metrics``); a study turns typed
parameters into many runs and their results. The studies' own functions take typed parameters and
plain values; only their CLI adapters (``run_from_config``) read a DictConfig, and only
:mod:`~cbh_exu.app.task_files` calls Hydra (to compose a task by its name).

- :mod:`cbh_exu.studies.task_spec`, :mod:`~cbh_exu.studies.task_points` -- a task file's schema
  and validation; the sweep points from the command line and the ε → design map;
- :mod:`cbh_exu.app.task_files` -- a task by its name, composed by Hydra (the running app's
  search path and overrides; the one place that reads ``conf/task/``);
- :mod:`cbh_exu.studies.sweep` (with :mod:`~cbh_exu.studies.sweep_points`: points, keys, rows)
  -- run a sweep, resumable, on the pool; its best design; ``kind: sweep``;
- :mod:`cbh_exu.studies.optimize` -- the report's procedure, sweeps in turn (``kind: optimize``);
- :mod:`cbh_exu.studies.evaluate` -- one point: simulate it, never raise (every study uses it);
- :mod:`cbh_exu.studies.store` -- the results store of a run folder (SQLite, ``results.csv`` its
  export): nothing lost with several writers, nothing mixed from another config;
- :mod:`cbh_exu.studies.pool` -- the worker pool (spawned processes that end with their parent)
  and the parent's signals (SIGTERM ends a study like Ctrl-C);
- :mod:`cbh_exu.studies.plots` -- speed versus ε, the best point and the edge of the range;
- :mod:`cbh_exu.studies.robustness`, :mod:`cbh_exu.studies.continuation` -- K rotor phases of
  one design; a frequency sweep carried in one run;
- :mod:`cbh_exu.studies.lateral` -- the spatial robot perturbed out of its plane
  (``task=lateral``): heading drift per metre, lateral drift, roll, upright;
- ``task=search`` (Optuna): :mod:`~cbh_exu.studies.search` (the study loop, outputs),
  :mod:`~cbh_exu.studies.study` (storage, sampler, budget, stale trials),
  :mod:`~cbh_exu.studies.space` (the box of parameters), :mod:`~cbh_exu.studies.constraints`
  (feasibility: stress, gait; the score), :mod:`~cbh_exu.studies.evaluation` (one design, plain
  or robust over K phases), :mod:`~cbh_exu.studies.trials` (``trials.csv``),
  :mod:`~cbh_exu.studies.search_plots`;
- ``task=compare_methods``: :mod:`~cbh_exu.studies.compare`; ``task=sensitivity`` and
  ``task=gait_map`` (SALib): :mod:`~cbh_exu.studies.sensitivity`.

A task kind ``K`` not in :data:`cbh_exu.app.tasks.TASKS` runs
``cbh_exu.studies.K:run_from_config`` (so a new kind is that module and its task file).
"""
