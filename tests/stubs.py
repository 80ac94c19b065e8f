"""Stand-ins for the physics in tests of the studies' machinery (tables, resume, plots).

:func:`stub` turns a function ``params -> metrics`` (a known answer: e.g. speed = depth) into an
evaluation function for a study's ``evaluate_fn`` (the studies take
:class:`cbh_exu.evaluate.Evaluation`); it is a module-level class, so it pickles to workers.
"""

from __future__ import annotations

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
