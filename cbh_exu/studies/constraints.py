"""What a built robot must satisfy, as a number: feasibility, violation and the search score.

A design is **feasible** when its run is a success in the sense of :mod:`cbh_exu.analysis.metrics`
(it ran to the end and did not fall) and, with the limits of :class:`Constraints`:

- ``max_stress_ratio`` (default 1): max_bending_stress / yield strength ≤ the limit; a beam
  that yields (ratio ≥ 1) is never feasible, a limit below 1 is a safety factor;
- ``min_hop_height`` [m] (default off): the lifting foot edge's median apex height
  ``lift_height_median`` ≥ the limit (rules out the skipping/shuffling gaits);
- ``max_slide_share`` [-] (default off): the share of stance time the foot edges slide ≤ limit.

:func:`violation` sums the (dimensionless) amounts by which a run misses them: 1 for a run that
failed or fell, and for each limit the relative excess (e.g. a stress ratio of 1.2 against 1.0
adds 0.2; a hop of 3 mm against 10 mm adds 0.7). It is 0 exactly for feasible runs.

:func:`score` is what a search maximizes: the speed [m/s] of a feasible run; for an infeasible
one, ``mode='penalty'`` gives min(speed, 0) − :data:`PENALTY`·(1 + violation) — below every
feasible speed and smaller the further off, so that samplers are led back into the feasible
region — and ``mode='filter'`` gives None (the trial counts as failed: samplers ignore it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

#: [m/s] offset of an infeasible design's score below 0 (hoppers move at well under 1 m/s)
PENALTY = 1.0
MODES = ("penalty", "filter")


class ConstraintError(ValueError):
    """A constraint setting is invalid (one line)."""


@dataclass(frozen=True)
class Constraints:
    """Limits of a feasible design (module docstring); None switches a gait limit off."""

    max_stress_ratio: float = 1.0  # [-] <= 1
    min_hop_height: float | None = None  # [m]
    max_slide_share: float | None = None  # [-] in (0, 1]

    def __post_init__(self) -> None:
        r = self.max_stress_ratio
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 < r <= 1:
            raise ConstraintError(f"task.max_stress_ratio must be in (0, 1] (got {r!r}): a beam"
                                  " that yields (ratio >= 1) is never a success")
        h = self.min_hop_height
        if h is not None and (isinstance(h, bool) or not isinstance(h, (int, float))
                              or not h > 0):
            raise ConstraintError(f"task.min_hop_height must be > 0 m or null (got {h!r})")
        s = self.max_slide_share
        if s is not None and (isinstance(s, bool) or not isinstance(s, (int, float))
                              or not 0 < s <= 1):
            raise ConstraintError(f"task.max_slide_share must be in (0, 1] or null (got {s!r})")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _f(m: Mapping[str, Any], key: str) -> float:
    try:
        return float(m.get(key, math.nan))
    except (TypeError, ValueError):
        return math.nan


def violation(m: Mapping[str, Any], c: Constraints) -> float:
    """The summed relative amount [-] by which the run's metrics ``m`` miss the limits (0: the
    design is feasible). Missing or NaN metrics count as missed (a run without a window has no
    hop height)."""
    ran = bool(m.get("ok", False)) and not bool(m.get("fallen", False)) and (
        bool(m.get("success", False)) or bool(m.get("yielded", False)))
    v = 0.0 if ran else 1.0
    ratio = _f(m, "stress_ratio")
    if math.isfinite(ratio):
        v += max(0.0, ratio / c.max_stress_ratio - 1.0)
        if ratio >= 1.0 and v == 0.0:  # exactly at yield with limit 1
            v = 1e-9
    elif ran:
        v += 1.0  # no stress could be computed for a run that ran: do not trust it
    if c.min_hop_height is not None:
        h = _f(m, "lift_height_median")
        v += max(0.0, 1.0 - h / c.min_hop_height) if math.isfinite(h) else 1.0
    if c.max_slide_share is not None:
        s = _f(m, "slide_share")
        v += max(0.0, s / c.max_slide_share - 1.0) if math.isfinite(s) else 1.0
    return v


def feasible(m: Mapping[str, Any], c: Constraints) -> bool:
    """True when the run meets every limit (:func:`violation` is 0)."""
    return violation(m, c) == 0.0


def score(m: Mapping[str, Any], c: Constraints, mode: str = "penalty") -> float | None:
    """The value a search maximizes for metrics ``m`` (module docstring); None = failed trial."""
    if mode not in MODES:
        raise ConstraintError(f"task.constraint_mode must be one of {', '.join(MODES)}"
                              f" (got {mode!r})")
    v = violation(m, c)
    speed = _f(m, "speed")
    if v == 0.0:
        return speed
    if mode == "filter":
        return None
    return min(speed if math.isfinite(speed) else 0.0, 0.0) - PENALTY * (1.0 + v)
