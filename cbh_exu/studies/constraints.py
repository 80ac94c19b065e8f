"""What a built robot must satisfy: Optuna constraint values, feasibility, violation, CMA-ES rank.

A design is **feasible** when its run is a success in the sense of :mod:`cbh_exu.analysis.metrics`
(it ran to the end and did not fall) and, with the limits of :class:`Constraints`:

- ``max_stress_ratio`` (default 1): max_bending_stress / yield strength ≤ the limit; a beam
  that yields (ratio ≥ 1) is never feasible, a limit below 1 is a safety factor;
- ``min_hop_height`` [m] (default off): the lifting foot edge's median apex height
  ``lift_height_median`` ≥ the limit (rules out the skipping/shuffling gaits);
- ``max_slide_share`` [-] (default off): the share of stance time the foot edges slide ≤ limit.

:func:`constraint_values` gives them as Optuna constraints
(:func:`cbh_exu.studies.study.set_constraints`: a value ≤ 0 is met, > 0 says by how much it is
missed, dimensionless): ``ran`` (0 ran through without falling, 1 failed or fell),
``stress_ratio`` (ratio / limit − 1), and with their limits ``min_hop_height`` (1 − lift /
limit) and ``max_slide_share`` (share / limit − 1); a metric that could not be computed misses
its limit by 1. :func:`violation` is the sum of the missed amounts (0 exactly for feasible runs;
e.g. a stress ratio of 1.2 against 1.0 gives 0.2, a hop of 3 mm against 10 mm 0.7).

:func:`score` ranks runs for a sampler that cannot use constraints (CMA-ES, see
:mod:`cbh_exu.studies.study`): the speed [m/s] of a feasible run, min(speed, 0) −
:data:`PENALTY`·(1 + violation) for an infeasible one (below every feasible speed and lower the
further off, so the sampler is led back into the feasible region). The speed stays the value a
study stores and shows; only the CMA-ES ranking sees the penalty.

``task.constraint_mode`` (:data:`MODES`): ``constraints`` (default) tells every trial that ran
with its speed and its constraint values; ``filter`` tells infeasible trials as failed (samplers
ignore them). ``penalty``, the name of the default before the constraints were Optuna's, is read
as ``constraints`` (:func:`canonical_mode`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

log = logging.getLogger(__name__)

#: [m/s] offset of an infeasible design's CMA-ES rank below 0 (hoppers move at well under 1 m/s)
PENALTY = 1.0
MODES = ("constraints", "filter")
#: old spellings of a mode → the mode
OLD_MODES = {"penalty": "constraints"}
#: [-] the smallest miss of a beam exactly at yield with the limit 1 (a yielded beam never passes)
AT_YIELD = 1e-9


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

    def names(self) -> list[str]:
        """The names of the constraint values of :func:`constraint_values`, in their order."""
        return ["ran", "stress_ratio"] + [k for k in ("min_hop_height", "max_slide_share")
                                          if getattr(self, k) is not None]


def canonical_mode(mode: Any) -> str:
    """``task.constraint_mode`` as one of :data:`MODES` (an old spelling is read with a warning);
    one-line error for anything else."""
    if mode in OLD_MODES:
        new = OLD_MODES[mode]
        log.warning("task.constraint_mode=%s is now called %s: every trial that ran is told with"
                    " its speed and its Optuna constraints (CMA-ES still ranks infeasible trials"
                    " below feasible ones by the penalty)", mode, new)
        return new
    if mode not in MODES:
        raise ConstraintError(f"task.constraint_mode must be one of {', '.join(MODES)}"
                              f" (got {mode!r})")
    return str(mode)


def _f(m: Mapping[str, Any], key: str) -> float:
    try:
        return float(m.get(key, math.nan))
    except (TypeError, ValueError):
        return math.nan


def ran_through(m: Mapping[str, Any]) -> bool:
    """The run ran to its end without falling (a beam that yielded ran through)."""
    return bool(m.get("ok", False)) and not bool(m.get("fallen", False)) and (
        bool(m.get("success", False)) or bool(m.get("yielded", False)))


def constraint_values(m: Mapping[str, Any], c: Constraints) -> dict[str, float]:
    """The Optuna constraint values [-] of the run's metrics ``m`` (module docstring; ≤ 0: met),
    finite, named as :meth:`Constraints.names`."""
    ran = ran_through(m)
    out = {"ran": 0.0 if ran else 1.0}
    ratio = _f(m, "stress_ratio")
    if math.isfinite(ratio):
        v = ratio / c.max_stress_ratio - 1.0
        out["stress_ratio"] = max(v, AT_YIELD) if ratio >= 1.0 else v
    else:  # no stress: a run that ran is not trusted; one that did not is judged by `ran`
        out["stress_ratio"] = 1.0 if ran else 0.0
    if c.min_hop_height is not None:
        h = _f(m, "lift_height_median")
        out["min_hop_height"] = 1.0 - h / c.min_hop_height if math.isfinite(h) else 1.0
    if c.max_slide_share is not None:
        s = _f(m, "slide_share")
        out["max_slide_share"] = s / c.max_slide_share - 1.0 if math.isfinite(s) else 1.0
    return out


def violation_of(values: Mapping[str, float]) -> float:
    """The summed miss [-] of constraint values (their positive parts; 0: all met)."""
    return float(sum(v for v in values.values() if v > 0.0))


def violation(m: Mapping[str, Any], c: Constraints) -> float:
    """The summed relative amount [-] by which the run's metrics ``m`` miss the limits (0: the
    design is feasible). Missing or NaN metrics count as missed (a run without a window has no
    hop height)."""
    return violation_of(constraint_values(m, c))


def feasible(m: Mapping[str, Any], c: Constraints) -> bool:
    """True when the run meets every limit (:func:`violation` is 0)."""
    return violation(m, c) == 0.0


def rank_value(speed: float, viol: float) -> float:
    """The CMA-ES rank of a run of ``speed`` [m/s] missing its limits by ``viol`` [-]
    (module docstring); NaN speed counts as 0 for an infeasible run."""
    if viol == 0.0:
        return speed
    return min(speed if math.isfinite(speed) else 0.0, 0.0) - PENALTY * (1.0 + viol)


def score(m: Mapping[str, Any], c: Constraints) -> float:
    """The CMA-ES rank of metrics ``m`` (:func:`rank_value`; NaN for a feasible run without a
    speed, which cannot be)."""
    return rank_value(_f(m, "speed"), violation(m, c))
