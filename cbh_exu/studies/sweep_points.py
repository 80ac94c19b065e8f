"""The points and rows of a sweep: each point's design and key, its row in ``results.csv``.

:func:`plan_points` makes the design of every ε of a task (a point whose design cannot be made
becomes a failed point, not an error); a point is keyed by the hash of its full parameter set
(:func:`params_key`, the resume key) and its row by the hash of the config that makes it
(:func:`row_hash`). :func:`study_config` is what a sweep folder belongs to (the task's ε → design
map and the base parameters). :func:`columns_for` and :func:`point_row` are the table's columns
and a finished point's row (typed values; ``results.csv`` shows them formatted):
``task, index, eps``, ``xi`` (tasks with ξ couplings), every coupled parameter's value, then
every metric of :data:`cbh_exu.analysis.metrics.METRICS` in its order (``success`` as the
report's code: 1 ran to the end without falling and the beam did not yield, 0 fell or yielded,
-1 failed: solver failure, non-finite state or an exception) and ``key``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..analysis.metrics import METRICS, success_code
from ..evaluate import one_line
from ..params import HopperParams
from .store import config_hash
from .task_points import check_applicable, coupled_point, element_length
from .task_spec import TaskError, TaskSpec

__all__ = ["METRIC_COLUMNS", "TIMING_COLUMNS", "SweepPoint", "columns_for", "params_key",
           "plan_points", "point_row", "row_hash", "study_config", "success_code"]

#: the metric columns of every results table, in the order of the one table of metric facts
METRIC_COLUMNS: list[str] = list(METRICS)
#: columns that differ between two runs of the same point (left out of determinism checks)
TIMING_COLUMNS = ("wall_time",)


def params_key(p: HopperParams) -> str:
    """A stable hash of the full parameter set (the resume key of a point)."""
    return config_hash(p.to_dict())


def _task_map(task: TaskSpec) -> dict[str, Any]:
    """The part of a task that makes a point's design from ε (not its default range or text)."""
    d = task.to_dict()
    return {k: d[k] for k in ("name", "mode", "couplings", "xi_couplings", "parameter")}


def study_config(task: TaskSpec, base: HopperParams) -> dict[str, Any]:
    """What a sweep folder belongs to: the task's ε → design map and the base parameters.

    Not the ε values, ``n`` or ``workers`` (a resume may add points or run them elsewhere), nor
    the folder's path.
    """
    return {"kind": "sweep", "task": _task_map(task), "base": base.to_dict()}


@dataclass
class SweepPoint:
    """One ε of a sweep: its design (None when it cannot be made: ``error`` says why) and key."""

    index: int
    eps: float
    params: HopperParams | None  # None when the design cannot be built (failed point)
    info: dict[str, float]
    key: str
    error: str = ""


def plan_points(task: TaskSpec, base: HopperParams, eps: Sequence[float]) -> list[SweepPoint]:
    """The design of every point; a point whose design cannot be made becomes a failed point."""
    check_applicable(task, base)
    l0 = element_length(base) if task.xi_couplings else None
    out = []
    for i, e in enumerate(eps):
        try:
            p, info = coupled_point(task, base, float(e), l_elem0=l0)
            out.append(SweepPoint(i, float(e), p, info, params_key(p)))
        except (TaskError, ValueError) as exc:
            key = hashlib.sha256(f"{task.name}|{e!r}|{params_key(base)}".encode()).hexdigest()[:20]
            out.append(SweepPoint(i, float(e), None, {}, key, str(exc)))
    return out


def row_hash(task: TaskSpec, base: HopperParams, pt: SweepPoint,
             robust: int | None = None) -> str:
    """The hash of the config that produces a point's row: its resolved parameters (the sim
    settings among them), the task and, for ``robust`` = K, the number of rotor phases."""
    made_of = ({"params": pt.params.to_dict()} if pt.params is not None
               else {"base": base.to_dict(), "eps": pt.eps})
    one = config_hash({"task": _task_map(task), **made_of})
    return one if robust is None else config_hash({"row": one, "robust": robust})


def columns_for(task: TaskSpec) -> list[str]:
    """The columns of a sweep's ``results.csv`` (module docstring), in order."""
    cols = ["task", "index", "eps"]
    if task.xi_couplings:
        cols.append("xi")
    return cols + task.coupled + METRIC_COLUMNS + ["key"]


def point_row(task: TaskSpec, pt: SweepPoint, m: Mapping[str, Any]) -> dict[str, Any]:
    """The row of a finished point (typed values; ``m``: the evaluation's metrics)."""
    row: dict[str, Any] = {"task": task.name, "index": pt.index, "eps": pt.eps}
    row.update(pt.info)
    row.update({k: m.get(k) for k in METRIC_COLUMNS})
    row.update(success=success_code(m), reason=one_line(m.get("reason", "")), key=pt.key)
    return row


def row_metrics(row: Mapping[str, Any]) -> dict[str, Any]:
    """The metrics of a stored point's row (typed values; ``success`` back to a flag), for the
    same feasibility rules a search applies (:mod:`cbh_exu.studies.constraints`)."""
    m = {k: row.get(k) for k in METRIC_COLUMNS}
    m["success"] = row.get("success") == 1
    return m
