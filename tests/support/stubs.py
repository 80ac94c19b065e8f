"""Stand-ins for the physics in tests of the studies' machinery (tables, resume, plots).

Shared by the in-process study tests and the worker scripts they start (``tests/`` on their
PYTHONPATH).

:func:`stub` turns a function ``params -> metrics`` (a known answer: e.g. speed = depth) into an
evaluation function for a study's ``evaluate_fn`` (the studies take
:class:`cbh_exu.evaluate.Evaluation`); it is a module-level class, so it pickles to workers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from cbh_exu.evaluate import Evaluation
from cbh_exu.params import HopperParams


@dataclass(frozen=True)
class stub:  # noqa: N801 -- used like a function
    """``stub(fn)(p)``: the evaluation of ``p`` with the metrics ``fn(p)`` (one start)."""

    fn: Callable[[HopperParams], Mapping[str, Any]]

    def __call__(self, p: HopperParams) -> Evaluation:
        return Evaluation.from_metrics(p, self.fn(p))


#: [m] thicker beams than this yield in :func:`yielding_fast`
T_YIELD = 1.6e-3


def yielding_fast(p: HopperParams) -> dict:
    """A stand-in whose speed grows with the thickness, while beams thicker than T_YIELD yield:
    the fastest designs are infeasible; omega > 36 rad/s fails to run."""
    d = p.design
    ratio = d.thickness / T_YIELD
    m = {"ok": True, "success": ratio < 1, "fallen": False, "yielded": ratio >= 1,
         "speed": 0.05 + 100.0 * d.thickness, "stress_ratio": ratio,
         "max_bending_stress": 2.41e8 * ratio, "lift_height_median": 0.01 * d.width / 0.03,
         "slide_share": 0.5, "gait": "hop_1to1" if d.omega < 25 else "shuffle",
         "wall_time": 0.0}
    if d.omega > 36:
        m.update(ok=False, success=False, yielded=False, speed=math.nan, stress_ratio=math.nan,
                 max_bending_stress=math.nan, reason="solver failed (stand-in)")
    return m


def expected_constraints(p_values: dict) -> list[float]:
    """The constraint values [ran, stress_ratio] of a trial of :func:`yielding_fast`, computed
    here from its parameters."""
    if p_values["design.omega"] > 36:
        return [1.0, 0.0]
    ratio = p_values["design.thickness"] / T_YIELD
    return [0.0, max(ratio - 1.0, 1e-9) if ratio >= 1 else ratio - 1.0]
