"""Shared by the bench scripts: wall and CPU time of one :func:`cbh_exu.simulation.run.simulate`."""

from __future__ import annotations

import time

from cbh_exu.params import HopperParams
from cbh_exu.simulation import Result, simulate


def measure(p: HopperParams) -> tuple[float, float, Result]:
    """(wall [s], CPU [s], result) of ``simulate(p)``: build, solve and metrics."""
    c0, t0 = time.process_time(), time.perf_counter()
    res = simulate(p)
    return time.perf_counter() - t0, time.process_time() - c0, res
