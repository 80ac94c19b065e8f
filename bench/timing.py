"""Shared by the bench scripts: wall and CPU time of one :func:`cbh_exu.simulation.run.simulate`."""

from __future__ import annotations

import time
from typing import Any

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.simulation import Result, simulate


def measure(p: HopperParams) -> tuple[float, float, Result, dict[str, Any]]:
    """(wall [s], CPU [s], result, metrics) of ``simulate(p)`` and its metrics: build, solve and
    metrics timed together (a failed run's metrics: NaN speed)."""
    c0, t0 = time.process_time(), time.perf_counter()
    res = simulate(p)
    m = compute_metrics(res) if res.ok else {"speed": float("nan")}
    return time.perf_counter() - t0, time.process_time() - c0, res, m
