"""Bending stress in the beam over a run, against the material's yield strength.

The report's conclusion asks for "a model which checks for plastic deformations in the beam
structure". For an Euler–Bernoulli beam of thickness t the largest stress of a cross-section is
at its outer fibre, c = t/2 from the middle:

    σ = M·c/I = M/W = E·(t/2)·|Δκ|   [Pa],    W = I/c = w·t²/6 (section modulus),

M [N·m] the bending moment and Δκ [1/m] the change of curvature from the stress-free (curved)
shape. Per beam model:

- **chains** (``rigid_chain``, ``hencky_chain``): joint i's spring k_i [N·m/rad] carries the
  moment M_i = k_i·Δβ_i (Δβ_i [rad] its deviation from the rest angle), so σ_i = k_i·|Δβ_i|/W.
  For the report's chain, k = E·I/l_elem, this is σ = E·(t/2)·|Δβ|/l_elem: a chord of length l
  turning by Δβ stands for Δκ = Δβ/l. (The Hencky chain's clamp springs 2·E·I/l stand for half an
  element and give twice that at the clamps.) The chain has N joints for ``beam.n_elements`` = N:
  joint 0 at the foot, joints 1 … N−2 between the N−1 elastic chords and joint N−1 between the
  last chord and the rigid head (:mod:`cbh_exu.beams.layout`), which itself does not bend.
- **ANCF**: Δκ = κ − κ₀ at the Gauss points of every element from the nodal coordinates (cubic
  Hermite interpolation; κ = (r'×r'')/(r'·r'), the curvature ObjectANCFCable2D uses, κ₀ that of
  the reference coordinates), σ = E·(t/2)·|Δκ|.

Left out: the joint dampers' moments (the report's d_elem = 0.003 N·m·s/rad against k_elem of
order 10 N·m/rad) and the axial stress N/(w·t) (newtons over ~3e-5 m²: well below 1 MPa).

:func:`stress_metrics` gives ``max_bending_stress`` [Pa] (the largest σ over the samples of the
measurement window and the beam), ``stress_ratio`` [-] (that over ``design.yield_strength``, the
material's σ_y by default; ≥ 1: the beam yields), ``t_max_stress`` [s] and
``max_stress_position`` [-] (arc length of the peak from the foot over the elastic beam's
length: 0 foot, 1 head base), and ``max_bending_stress_run`` [Pa], ``t_max_stress_run`` [s]
over all samples (the start included: the stress-free start's fall is a model-dependent
transient, not the design's steady load).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import HopperParams

#: Gauss points per ANCF element at which the curvature is evaluated
ANCF_GAUSS_POINTS = 5
#: the window's keys :func:`stress_metrics` returns (units: Pa, -, s, -)
STRESS_KEYS = ("max_bending_stress", "stress_ratio", "t_max_stress", "max_stress_position")
#: the whole run's keys :func:`stress_metrics` returns (units: Pa, s)
RUN_STRESS_KEYS = ("max_bending_stress_run", "t_max_stress_run")


@dataclass(frozen=True)
class BeamStress:
    """Bending stress σ [Pa] at the beam's evaluation points for every sample."""

    sigma: np.ndarray  # (T, P) [Pa], >= 0 (outer-fibre magnitude)
    position: np.ndarray  # (P,) [-] arc length from the foot over the elastic beam's length


def section_modulus(width: float, thickness: float) -> float:
    """W = I/(t/2) = w·t²/6 [m³] of the rectangular cross-section."""
    return width * thickness**2 / 6.0


def chain_joint_deviations(foot_pitch: np.ndarray, angles: np.ndarray,
                           rest_angles: np.ndarray) -> np.ndarray:
    """Δβ (T, N) [rad]: each segment's angle relative to its parent (the foot for segment 0)
    minus the joint's rest angle. ``foot_pitch`` (T,), ``angles`` (T, N) absolute [rad]."""
    rel = np.diff(np.concatenate([np.asarray(foot_pitch)[:, None], np.asarray(angles)], axis=1),
                  axis=1)
    return rel - np.asarray(rest_angles)[None, :]


def chain_stress(stiffness: np.ndarray, deviations: np.ndarray, width: float,
                 thickness: float) -> np.ndarray:
    """σ_i = k_i·|Δβ_i|/W [Pa] (T, N) of chain joints with springs k_i [N·m/rad]."""
    return np.abs(deviations) * np.asarray(stiffness)[None, :] / section_modulus(width, thickness)


def hermite_curvature(coords: np.ndarray, element_length: float, xi: np.ndarray) -> np.ndarray:
    """κ [1/m] (T, n_elements, len(xi)) of 2D ANCF cable elements at local ξ ∈ [0, 1].

    ``coords`` (T, n_nodes, 4): per node x, z, x', z' (position [m] and slope, the nodal
    coordinates of NodePoint2DSlope1); κ = (r'×r'')/(r'·r') with r(ξ) the cubic Hermite
    interpolation over ``element_length`` [m] (derivatives with respect to the reference arc
    length).
    """
    c = np.asarray(coords, dtype=float)
    le = float(element_length)
    r0, s0 = c[:, :-1, None, :2], c[:, :-1, None, 2:]
    r1, s1 = c[:, 1:, None, :2], c[:, 1:, None, 2:]
    x = np.asarray(xi, dtype=float)[None, None, :, None]
    d1 = ((-6 * x + 6 * x**2) * r0 + le * (1 - 4 * x + 3 * x**2) * s0
          + (6 * x - 6 * x**2) * r1 + le * (-2 * x + 3 * x**2) * s1) / le
    d2 = ((-6 + 12 * x) * r0 + le * (-4 + 6 * x) * s0 + (6 - 12 * x) * r1
          + le * (-2 + 6 * x) * s1) / le**2
    return (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / np.sum(d1**2, axis=-1)


def gauss_points(n: int = ANCF_GAUSS_POINTS) -> np.ndarray:
    """The n Gauss–Legendre points on [0, 1]."""
    x, _ = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0)


def ancf_stress(coords: np.ndarray, reference: np.ndarray, element_length: float,
                youngs_modulus: float, thickness: float,
                n_gauss: int = ANCF_GAUSS_POINTS) -> BeamStress:
    """σ = E·(t/2)·|κ − κ₀| [Pa] at the Gauss points of every element (see the module doc).

    ``coords`` (T, n_nodes, 4) and ``reference`` (n_nodes, 4): nodal coordinates of the deformed
    and the stress-free beam."""
    xi = gauss_points(n_gauss)
    kap = hermite_curvature(coords, element_length, xi)
    kap0 = hermite_curvature(np.asarray(reference)[None], element_length, xi)
    sigma = youngs_modulus * 0.5 * thickness * np.abs(kap - kap0)
    n_el = sigma.shape[1]
    pos = ((np.arange(n_el)[:, None] + xi[None, :]) / n_el).ravel()
    return BeamStress(sigma.reshape(sigma.shape[0], -1), pos)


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
