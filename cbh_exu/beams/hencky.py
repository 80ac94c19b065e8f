"""Convergent rigid chain (Hencky bar-chain) for the curved beam.

The report's chain (:func:`cbh_exu.beams.chain.rigid_chain`) puts one spring k = E·I/l at the lower
end of every element, including the clamp at the foot, and makes the top element rigid with the
head. Read as a quadrature of the bending compliance ∫ M²/(2·E·I) ds, that is a one-sided
(rectangle) rule: every spring stands for the full element above it, so the clamp spring is too
soft by a factor 2 and the top element's curvature is lost. Its tip deflection, and hence its
stiffness and frequencies, converge to Euler–Bernoulli only at first order, error ≈ c/N.

Hencky bar-chain, derived as the trapezoidal rule
-------------------------------------------------
Cut the beam of length S at the N+1 equal-chord nodes s_0 = 0 (clamp at the foot) … s_N = S
(clamp at the head) into N rigid bars of chord length l. A joint spring k_i at node i lumps the
bending compliance of the arc it represents, k_i = E·I/(length of that arc):

- interior nodes i = 1 … N−1 represent [s_i − l/2, s_i + l/2]: k = E·I/l;
- the clamp at the foot (node 0) represents only the half element [0, l/2]: k_0 = 2·E·I/l;
- the clamp at the head (node N) likewise: k_N = 2·E·I/l, a spring between the last bar and the
  rigid head.

For a cantilever under a tip load the joint rotations are M(s_i)/k_i and the tip deflection is
exactly the trapezoidal rule of ∫ M(s)·(S − s)/(E·I) ds, so the error is O(1/N²) (for the straight
cantilever δ_N = δ·(1 + 1/(2·N²))); large deflections and frequencies (lumped bar masses, also a
second-order rule) converge at second order as well.

Differences from the report's chain
-----------------------------------
- k_0 = 2·E·I/l instead of E·I/l at the foot;
- the beam is elastic up to its end: the head is a separate rigid segment of length l_elem
  attached at node N along the curve's end tangent (rest angle = end tangent − last chord), with a
  spring 2·E·I/l. Its mass is M_top (added by :class:`cbh_exu.robot.Robot` to the last segment,
  inertia M_top·l²/12, rotor axis at its middle) — the same head as the ANCF model
  (:mod:`cbh_exu.robot_ancf`). The chain therefore has N + 1 segments and N + 1 joint springs;
  ``kinematics()['nodes']`` has N + 2 rows, the last two being the head's extent.
- Joint damping is Kelvin–Voigt-like so that it converges too: the report's d_elem is read as the
  damping of the report's chain at N = 16 (:data:`REFERENCE_N`), i.e. a bending damping
  d_b = d_elem·l_16 [N·m²·s]; joint i gets d_i = d_b·k_i/(E·I) (∝ its stiffness). At N = 16 the
  interior joints have exactly d_elem.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import discretize, make_curve
from ..params import HopperParams
from .chain import ChainBeam, discretize_design, element_mass

#: The report's discretization (section 2.1.3); used to convert d_elem to a bending damping.
REFERENCE_N = 16


def end_tangent_angle(p: HopperParams) -> float:
    """Absolute angle [rad] of the centre curve's tangent at the head end (offset included)."""
    d = p.design
    curve = make_curve(d.shape, **d.curve_params())
    h = 1e-7
    e = curve.point(1.0) - curve.point(1.0 - h)
    return float(math.atan2(e[1], e[0]) + d.offset_angle)


def start_tangent_angle(p: HopperParams) -> float:
    """Absolute angle [rad] of the centre curve's tangent at the foot (offset included)."""
    d = p.design
    curve = make_curve(d.shape, **d.curve_params())
    h = 1e-7
    e = curve.point(h) - curve.point(0.0)
    return float(math.atan2(e[1], e[0]) + d.offset_angle)


def bending_damping(p: HopperParams) -> float:
    """Bending (Kelvin–Voigt) damping d_b = d_elem·l_16 [N·m²·s] shared by Hencky chain and ANCF."""
    d = p.design
    curve = make_curve(d.shape, **d.curve_params())
    l16 = discretize(curve, REFERENCE_N).element_length
    return p.beam.joint_damping_d * l16


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def hencky_chain(p: HopperParams) -> ChainBeam:
    """Hencky bar-chain of ``beam.n_elements`` bars plus the rigid head segment (see module doc)."""
    disc = discretize_design(p)
    d, n = p.design, disc.n_elements
    length = disc.element_length
    ei = d.E * d.second_moment_I
    k = ei / length
    stiffness = np.full(n + 1, k)
    stiffness[0] = 2.0 * k
    stiffness[-1] = 2.0 * k
    damping = bending_damping(p) * stiffness / ei
    m = element_mass(d.rho, d.width, d.thickness, length)
    masses = np.append(np.full(n, m), 0.0)  # head segment: M_top is added by Robot
    inertias = np.append(np.full(n, m * length**2 / 12.0), 0.0)
    head_rest = _wrap(end_tangent_angle(p) - float(disc.element_angles[-1]))
    rest = np.append(np.asarray(disc.turning_angles, dtype=float), head_rest)
    return ChainBeam(
        lengths=np.full(n + 1, length),
        masses=masses,
        inertias=inertias,
        stiffness=stiffness,
        damping=damping,
        rest_angles=rest,
        discretization=disc,
    )


def beam_end_segment(p: HopperParams, beam: ChainBeam) -> int:
    """Index of the chain segment whose far end is the beam's end (node N) for ``beam.kind``."""
    return beam.n_segments - 2 if p.beam.kind == "hencky_chain" else beam.n_segments - 1
