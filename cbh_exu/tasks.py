"""Optimization tasks (report chapter 3): the old import path of the task specs and their points.

The code lives in :mod:`cbh_exu.studies.task_spec` (the schema of a task file and its
validation: :class:`TaskSpec`, :func:`task_from_dict`) and :mod:`cbh_exu.studies.task_points`
(the sweep points from the command line, :func:`eps_values`, and the ε → design map,
:func:`coupled_point`); task files are read by :mod:`cbh_exu.studies.task_files`. This module
re-exports them so that ``from cbh_exu.tasks import ...`` keeps working.
"""

from __future__ import annotations

from ._compat import moved
from .studies.task_points import (
    FAR_FACTOR,
    FAR_WIDTHS,
    check_applicable,
    coupled_point,
    element_length,
    eps_values,
    follow_range,
    get_value,
    range_warning,
)
from .studies.task_spec import (
    FOLLOW,
    KINDS,
    MODES,
    TaskError,
    TaskSpec,
    numeric_parameters,
    task_from_dict,
)

__all__ = [
    "FAR_FACTOR",
    "FAR_WIDTHS",
    "FOLLOW",
    "KINDS",
    "MODES",
    "TaskError",
    "TaskSpec",
    "check_applicable",
    "coupled_point",
    "element_length",
    "eps_values",
    "follow_range",
    "get_value",
    "numeric_parameters",
    "range_warning",
    "task_from_dict",
]

moved(__name__,
      'cbh_exu.studies.task_spec and cbh_exu.studies.task_points')
