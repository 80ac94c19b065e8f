"""An Optuna study's trials as a table: ``trials.csv`` of ``task=search`` (one row per trial).

Columns: ``number`` (Optuna's trial number), ``state`` (COMPLETE; FAIL for a run without a
speed, and in filter mode for an infeasible one), ``value`` [m/s] (the value the study holds: the
speed, NaN for a FAIL), ``feasible`` (1/0), ``violation`` [-] (the summed miss of the trial's
Optuna constraints, :mod:`cbh_exu.studies.constraints`), the box's parameters (SI units, e.g.
``design.thickness`` [m]), then the run's metrics (:mod:`cbh_exu.analysis.metrics`): ``success``
(the package's code, :func:`cbh_exu.studies.sweep_points.success_code`: 1 succeeded, 0 fell or
yielded, -1 failed to run), ``speed`` [m/s], the
gait (``gait``, ``hop_1to1``, ``lift_height_median`` [m], ``lifts_per_turn``, ``flight_share``,
``slide_share``, ``hop_height_mean``/``hop_height_max`` [m], ``hop_frequency`` [Hz],
``duty_factor``), the stress (``max_bending_stress`` [Pa], ``stress_ratio``, ``yielded``),
``cost_of_transport``, ``motor_power_mean`` [W], with ``task.robust`` the start summary
(``speed_median``/``min``/``max`` [m/s], ``hop_fraction``, ``success_fraction``), ``reason``,
``wall_time`` [s] and ``worker`` (host:pid that evaluated it). Trials that were never evaluated
(interrupted, left by a dead process, over the budget) are not rows.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..analysis.metrics import METRICS
from .space import SearchSpace
from .store import write_csv
from .sweep_points import success_code

#: user attribute: host:pid of the process that evaluates a trial
OWNER = "worker"
#: user attribute of an evaluated trial: its metrics (plain values) with ``violation`` [-]
METRICS_ATTR = "metrics"
#: user attribute of an evaluated trial: it met every constraint (a column in optuna-dashboard)
FEASIBLE_ATTR = "feasible"
#: user attribute of trials that do not count towards the budget (and are no rows)
BUDGET_VOID = "void"

#: the metric columns: every metric of the one table of metric facts, in its order
METRIC_COLUMNS: list[str] = list(METRICS)


def columns(space: SearchSpace) -> list[str]:
    return ["number", "state", "value", "feasible", "violation", *space.names, *METRIC_COLUMNS,
            OWNER]


def trial_rows(study: Any, space: SearchSpace) -> list[dict[str, Any]]:
    """The evaluated trials of ``study`` as rows (module docstring), by trial number."""
    from optuna.trial import TrialState

    rows = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL)):
        m = t.user_attrs.get(METRICS_ATTR)
        if m is None or BUDGET_VOID in t.user_attrs:
            continue
        row: dict[str, Any] = {"number": t.number, "state": t.state.name,
                               "value": float(t.value) if t.value is not None else math.nan,
                               "feasible": bool(m.get("feasible", False)),
                               "violation": m.get("violation", math.nan),
                               OWNER: t.user_attrs.get(OWNER, "")}
        row.update({k: float(t.params[k]) for k in space.names if k in t.params})
        row.update({k: m[k] for k in METRIC_COLUMNS if k in m})
        row["success"] = success_code(m)
        rows.append(row)
    return sorted(rows, key=lambda r: r["number"])


def write_trials(rows: Sequence[dict[str, Any]], space: SearchSpace, path: Path) -> Path:
    """Write ``trials.csv`` atomically (the one CSV writer: :func:`cbh_exu.studies.store.write_csv`:
    floats with every digit, flags 1/0)."""
    return write_csv(path, rows, columns(space))


def read_trials(path: Path) -> list[dict[str, str]]:
    """Rows of a ``trials.csv`` (strings, as written)."""
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))
