"""The application edge: the command line, Hydra configs, run folders, exit statuses.

Nothing below this package imports it (``tests/unit/test_architecture.py``): the physics and the
studies take typed parameters and plain values; here a Hydra config becomes them, and their
results become files, log lines and exit codes.

- :mod:`.cli` -- ``python -m cbh_exu``: Hydra's entry, argv rewriting, one-line errors, exit codes;
- :mod:`.config` -- the typed schema (generated from :mod:`cbh_exu.params`), config → parameters;
- :mod:`.tasks` -- the task kinds (one table: runner, resumable, recording, help);
- :mod:`.runners` -- each task kind's adapter: a config → a study's typed settings → its result;
- :mod:`.task_files` -- a task file by its name, composed by Hydra (optimize stages, searches);
- :mod:`.outputs` -- the files of a single run (metrics.json, trajectory, summary.png, GIF);
- :mod:`.collect` -- a multirun's jobs collected into one table (a Hydra callback);
- :mod:`.exit_status` -- the exit statuses of jobs, whatever the launcher;
- :mod:`.console` -- a command's final result on stdout and in the run's log.
"""
