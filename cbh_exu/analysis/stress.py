"""A run's bending-stress metrics, against the material's yield strength.

The report's conclusion asks for "a model which checks for plastic deformations in the beam
structure". Every robot gives the bending stress σ [Pa] along its elastic beam
(:meth:`~cbh_exu.robots.protocol.HopperModel.bending_stress`; the formulas per beam model:
:mod:`cbh_exu.beams.stress`). :func:`stress_metrics` gives ``max_bending_stress`` [Pa] (the
largest σ over the samples and the beam), ``stress_ratio`` [-] (that over
``design.yield_strength``, the material's σ_y by default; ≥ 1: the beam yields), ``t_max_stress``
[s] and ``max_stress_position`` [-] (arc length of the peak from the foot over the elastic beam's
length: 0 foot, 1 head base).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..beams.stress import BeamStress
from ..params import HopperParams

#: keys :func:`stress_metrics` returns (units: Pa, -, s, -)
STRESS_KEYS = ("max_bending_stress", "stress_ratio", "t_max_stress", "max_stress_position")


def beam_stress(robot: Any, q: np.ndarray, kin: dict[str, np.ndarray] | None = None
                ) -> BeamStress:
    """The bending stress of samples ``q`` (T, n) of any robot of
    :func:`cbh_exu.robots.build_robot`: its :meth:`~cbh_exu.robots.protocol.HopperModel.
    bending_stress` (chain robots: from ``kinematics``' foot pitch and segment angles, reused when
    ``kin`` is given; the ANCF robot: from its nodal coordinates)."""
    method = getattr(robot, "bending_stress", None)
    if method is None:
        raise TypeError(f"no bending stress for a robot of type {type(robot).__name__}"
                        " (a HopperModel has a bending_stress method)")
    return method(np.atleast_2d(q), kin)


def stress_metrics(p: HopperParams, robot: Any, t: np.ndarray, q: np.ndarray,
                   kin: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """``max_bending_stress`` [Pa], ``stress_ratio`` [-], ``t_max_stress`` [s] and
    ``max_stress_position`` [-] over the samples ``t`` (T,), ``q`` (T, n) (module doc);
    non-finite samples (a run that broke down) are skipped, NaN when none is left."""
    nan = {"max_bending_stress": math.nan, "stress_ratio": math.nan, "t_max_stress": math.nan,
           "max_stress_position": math.nan}
    if len(t) == 0:
        return nan
    st = beam_stress(robot, q, kin)
    sigma = np.where(np.isfinite(st.sigma), st.sigma, -1.0)
    k = int(np.argmax(sigma))
    i, j = divmod(k, sigma.shape[1])
    if sigma[i, j] < 0:
        return nan
    peak = float(sigma[i, j])
    return {"max_bending_stress": peak, "stress_ratio": peak / p.design.sigma_y,
            "t_max_stress": float(t[i]), "max_stress_position": float(st.position[j])}
