"""Bending stress σ [Pa] of the beam models: what a bent beam's outer fibre carries.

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

A run's stress metrics (peak, ratio to yield, where and when) are
:mod:`cbh_exu.analysis.stress`'s; every robot answers its own :meth:`bending_stress` with these.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Gauss points per ANCF element at which the curvature is evaluated
ANCF_GAUSS_POINTS = 5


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


