"""The points and rows of a sweep: each point's design and key, its row in ``results.csv``.

:func:`plan_points` makes the design of every ε of a task (a point whose design cannot be made
becomes a failed point, not an error); a point is keyed by the hash of its full parameter set
(:func:`params_key`, the resume key) and its row by the hash of the config that makes it
(:func:`row_hash`). :func:`study_config` is what a sweep folder belongs to (the task's ε → design
map and the base parameters). :func:`columns_for` and :func:`point_row` are the table's columns
and a finished point's row (values formatted as ``results.csv`` holds them):
``task, index, eps``, ``xi`` (tasks with ξ couplings), every coupled parameter's value,
``success`` (1 ran to the end without falling and the beam did not yield, 0 fell or yielded, -1
failed: solver failure, non-finite state or an exception -- the report's -1), ``speed`` [m/s]
and the other metrics (:data:`METRIC_COLUMNS`), ``reason``, ``wall_time`` [s] and ``key``.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..params import HopperParams
from .evaluate import one_line
from .store import StoreError, config_hash, format_value
from .task_points import check_applicable, coupled_point, element_length
from .task_spec import TaskError, TaskSpec

__all__ = ["METRIC_COLUMNS", "ROBUST_COLUMNS", "TIMING_COLUMNS", "SweepPoint", "columns_for",
           "legacy_checks", "params_key", "plan_points", "point_row", "row_hash",
           "study_config", "success_code"]

#: metrics recorded for every point (cbh_exu.metrics), after success and speed
METRIC_COLUMNS = ["ok", "fallen", "t_fall", "distance", "hop_height_mean", "hop_height_max",
                  "hop_frequency", "duty_factor", "omega_error_rms", "omega_error_max",
                  "motor_power_mean", "cost_of_transport", "total_mass", "steps",
                  "newton_iterations", "sim_wall_time", "gait", "hop_1to1", "lifts_per_turn",
                  "lift_height_median", "slide_share", "flight_share", "max_bending_stress",
                  "stress_ratio", "yielded"]
#: columns of a robust=K sweep (cbh_exu.studies.robustness.SUMMARY_KEYS)
ROBUST_COLUMNS = ("speed_median", "speed_min", "speed_max", "hop_fraction", "success_fraction",
                  "n_starts")
#: columns that differ between two runs of the same point (left out of determinism checks)
TIMING_COLUMNS = ("wall_time", "sim_wall_time")
_KEY = re.compile(r"[0-9a-f]{20}")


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


def legacy_checks(task: TaskSpec, base: HopperParams, robust: int | None = None
                  ) -> tuple[Callable[[Mapping[str, str]], str | None],
                              Callable[[Mapping[str, str]], str]]:
    """Checks of the rows of a results.csv written before the store (see ResultsStore)."""
    cache: dict[float, SweepPoint] = {}

    def point(eps: float) -> SweepPoint:
        if eps not in cache:
            cache[eps] = plan_points(task, base, [eps])[0]
        return cache[eps]

    def check(row: Mapping[str, str]) -> str | None:
        key = row.get("key", "")
        if not _KEY.fullmatch(key):
            return f"its key {key!r} is cut or missing"
        if row.get("success") not in ("-1", "0", "1"):
            return f"success {row.get('success')!r} is not -1, 0 or 1"
        try:
            eps = float(row.get("eps", ""))
        except ValueError:
            return f"eps {row.get('eps')!r} is not a number"
        if row.get("task") != task.name:
            raise StoreError(f"a row of task {row.get('task')!r} where this sweep is task"
                             f" {task.name!r}; use a new hydra.run.dir, or delete the file to"
                             " start over")
        if point(eps).key != key:
            raise StoreError(f"the row for eps={eps:.6g} was computed with another config (its"
                             " key is not this sweep's point); use a new hydra.run.dir, or delete"
                             " the file to start over")
        return None

    return check, lambda row: row_hash(task, base, point(float(row["eps"])), robust)


def success_code(m: Mapping[str, Any]) -> int:
    """The ``success`` column: 1 succeeded, 0 fell or yielded, -1 failed (did not run through)."""
    if not m.get("ok", False):
        return -1
    return 1 if m.get("success", False) else 0


def columns_for(task: TaskSpec) -> list[str]:
    """The columns of a sweep's ``results.csv`` (module docstring), in order."""
    cols = ["task", "index", "eps"]
    if task.xi_couplings:
        cols.append("xi")
    cols += task.coupled + ["success", "speed"] + METRIC_COLUMNS + ["reason", "wall_time", "key"]
    return cols


def point_row(task: TaskSpec, pt: SweepPoint, m: Mapping[str, Any]) -> dict[str, str]:
    """The row of a finished point, as results.csv shows it."""
    row: dict[str, Any] = {"task": task.name, "index": pt.index, "eps": pt.eps}
    row.update(pt.info)
    row.update({k: m.get(k) for k in METRIC_COLUMNS})
    row.update({k: m[k] for k in ROBUST_COLUMNS if k in m})  # robust=K points
    row.update(success=success_code(m), speed=m.get("speed", math.nan),
               reason=one_line(m.get("reason", "")), wall_time=m.get("wall_time"), key=pt.key)
    return {k: format_value(v) for k, v in row.items()}
