"""One point of a sweep, optimize, search or robustness study: simulate it, never raise.

The lowest layer of :mod:`cbh_exu.studies`: it knows the simulation and nothing of tables, pools
or tasks, so every study (:mod:`cbh_exu.studies.sweep`, :mod:`cbh_exu.studies.robustness`, ...)
can use it without importing another study.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..simulation import simulate

if TYPE_CHECKING:
    from ..params import HopperParams
    from ..simulation import Result


def one_line(text: str) -> str:
    """The last non-empty line of ``text`` (of an exception's message: its gist)."""
    lines = [s.strip() for s in str(text).strip().splitlines() if s.strip()]
    return lines[-1] if lines else ""


def evaluate(p: HopperParams, simulate_fn: Callable[[HopperParams], Result] | None = None
             ) -> dict[str, Any]:
    """Simulate one point; never raises (an exception becomes a failed point with its reason).

    An interruption (KeyboardInterrupt) is not a failure of the point: it propagates.
    ``simulate_fn`` (default :func:`cbh_exu.simulation.simulate`) runs the simulation.
    ``wall_time`` [s] is the whole evaluation, ``sim_wall_time`` [s] the simulation's own.
    """
    run = simulate if simulate_fn is None else simulate_fn
    t0 = time.perf_counter()
    try:
        m = dict(run(p).metrics)
    except Exception as exc:  # noqa: BLE001 -- a failing point must not stop the sweep
        m = {"ok": False, "success": False, "speed": math.nan,
             "reason": f"exception {type(exc).__name__}: {one_line(exc)}"}
    m["sim_wall_time"] = m.pop("wall_time", math.nan)
    m["wall_time"] = time.perf_counter() - t0
    return m
