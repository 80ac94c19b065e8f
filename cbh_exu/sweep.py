"""Sweeps and the report's procedure: the old import path (``from cbh_exu.sweep import ...``).

The code lives in :mod:`cbh_exu.studies`:

- :mod:`cbh_exu.studies.sweep` -- run a sweep (:func:`run_sweep`, the CLI's
  :func:`run_from_config`), the worker pool's use, Ctrl-C, the best design;
- :mod:`cbh_exu.studies.sweep_points` -- plan the points, their keys and ``results.csv`` rows;
- :mod:`cbh_exu.studies.optimize` -- the report's procedure (:func:`run_optimize`,
  :func:`parse_stages`, :func:`run_optimize_from_config`);
- :mod:`cbh_exu.studies.task_files` -- a task by name, composed by Hydra (:func:`load_task`);
- :mod:`cbh_exu.studies.plots`, :mod:`cbh_exu.studies.store` -- plots, the results store.

This module re-exports their names so that tests, notebooks and benches written against
``cbh_exu.sweep`` keep working. (To replace the simulation in a test, patch
``cbh_exu.studies.sweep.simulate``: the sweep looks it up there.)
"""

from __future__ import annotations

from ._compat import moved
from .config import CONF_DIR
from .studies.evaluate import one_line as _one_line
from .studies.optimize import (
    DEFAULT_STAGES,
    SUMMARY_PARAMS,
    OptimizeResult,
    Stage,
    optimize_config,
    parse_stages,
    run_optimize,
    run_optimize_from_config,
    stage_line,
    write_optimize_outputs,
)
from .studies.plots import (
    OPTIMIZE_BASE_LABEL,
    best_row,
    edge_of_range,
    eps_text,
    plot_on,
    plot_optimize,
    plot_sweep,
)
from .studies.store import ResultsStore, StoreError, config_hash, format_value
from .studies.sweep import (
    EXPORT_EVERY_S,
    SweepInterrupted,
    SweepResult,
    evaluate,
    read_table,
    run_from_config,
    run_sweep,
    summary_line,
    write_best,
    write_table,
)
from .studies.sweep_points import (
    METRIC_COLUMNS,
    ROBUST_COLUMNS,
    TIMING_COLUMNS,
    SweepPoint,
    columns_for,
    params_key,
    plan_points,
    point_row,
    row_hash,
    study_config,
)
from .studies.task_files import load_task
from .studies.task_spec import TaskError, TaskSpec

_fmt = format_value  # kept for callers of the old name

__all__ = [
    "CONF_DIR",
    "DEFAULT_STAGES",
    "EXPORT_EVERY_S",
    "METRIC_COLUMNS",
    "OPTIMIZE_BASE_LABEL",
    "ROBUST_COLUMNS",
    "SUMMARY_PARAMS",
    "TIMING_COLUMNS",
    "OptimizeResult",
    "ResultsStore",
    "Stage",
    "StoreError",
    "SweepInterrupted",
    "SweepPoint",
    "SweepResult",
    "TaskError",
    "TaskSpec",
    "_one_line",
    "best_row",
    "columns_for",
    "config_hash",
    "edge_of_range",
    "eps_text",
    "evaluate",
    "load_task",
    "optimize_config",
    "params_key",
    "parse_stages",
    "plan_points",
    "plot_on",
    "plot_optimize",
    "plot_sweep",
    "point_row",
    "read_table",
    "row_hash",
    "run_from_config",
    "run_optimize",
    "run_optimize_from_config",
    "run_sweep",
    "stage_line",
    "study_config",
    "summary_line",
    "write_best",
    "write_optimize_outputs",
    "write_table",
]

moved(__name__,
      'cbh_exu.studies (sweep, sweep_points, optimize, task_files, plots, '
      'store)')
