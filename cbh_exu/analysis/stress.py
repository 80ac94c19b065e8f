"""A run's bending-stress metrics, against the material's yield strength.

The report's conclusion asks for "a model which checks for plastic deformations in the beam
structure". Every robot gives the bending stress σ [Pa] along its elastic beam
(:meth:`~cbh_exu.robots.protocol.HopperModel.bending_stress`; the formulas per beam model:
:mod:`cbh_exu.beams.stress`). :func:`stress_metrics` gives ``max_bending_stress`` [Pa] (the
largest σ over the samples and the beam), ``stress_ratio`` [-] (that over
``design.yield_strength``, the material's σ_y by default; ≥ 1: the beam yields), ``t_max_stress``
[s] and ``max_stress_position`` [-] (arc length of the peak from the foot over the elastic beam's
length: 0 foot, 1 head base) over the samples of the measurement window, and
``max_bending_stress_run`` [Pa], ``t_max_stress_run`` [s] over all samples (the start included:
the stress-free start's fall is a model-dependent transient, not the design's steady load).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..beams.stress import BeamStress
from ..params import HopperParams

#: the window's keys :func:`stress_metrics` returns (units: Pa, -, s, -)
STRESS_KEYS = ("max_bending_stress", "stress_ratio", "t_max_stress", "max_stress_position")
#: the whole run's keys :func:`stress_metrics` returns (units: Pa, s)
RUN_STRESS_KEYS = ("max_bending_stress_run", "t_max_stress_run")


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
                   kin: dict[str, np.ndarray] | None = None, *, window_from: int = 0
                   ) -> dict[str, float]:
    """``max_bending_stress`` [Pa], ``stress_ratio`` [-], ``t_max_stress`` [s] and
    ``max_stress_position`` [-] over the samples ``t[window_from:]``, ``q[window_from:]`` of
    ``t`` (T,), ``q`` (T, n) (module doc), and ``max_bending_stress_run`` [Pa] and
    ``t_max_stress_run`` [s] over all samples (the start included; the stress is evaluated once).
    Non-finite samples (a run that broke down) are skipped, NaN when none is left (the window
    keys also when ``window_from`` leaves no sample)."""
    nan = math.nan
    out = {k: nan for k in STRESS_KEYS}
    out.update(max_bending_stress_run=nan, t_max_stress_run=nan)
    if len(t) == 0:
        return out
    st = beam_stress(robot, q, kin)
    sigma = np.where(np.isfinite(st.sigma), st.sigma, -1.0)
    run = _peak(sigma, st.position, t)
    if run is not None:
        out.update(max_bending_stress_run=run[0], t_max_stress_run=run[1])
    window = _peak(sigma[window_from:], st.position, t[window_from:])
    if window is not None:
        out.update(max_bending_stress=window[0], stress_ratio=window[0] / p.design.sigma_y,
                   t_max_stress=window[1], max_stress_position=window[2])
    return out


def _peak(sigma: np.ndarray, position: np.ndarray, t: np.ndarray
          ) -> tuple[float, float, float] | None:
    """(σ [Pa], t [s], position [-]) of the largest entry of ``sigma`` (T, P) (non-finite ones
    are −1), None when there is none."""
    if sigma.size == 0:
        return None
    i, j = divmod(int(np.argmax(sigma)), sigma.shape[1])
    if sigma[i, j] < 0:
        return None
    return float(sigma[i, j]), float(t[i]), float(position[j])
