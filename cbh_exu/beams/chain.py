"""Rigid-body chain beams: N rigid elements joined by torsional spring-dampers.

The report's discretization (section 2.1.3, Table 2.3, appendix A): equal chords of length
l_elem on the centre curve, each a rigid element of mass m_elem = ρ·l·w·t and inertia m·l²/12 about
its centre, joined to its predecessor (the first one to the foot) by a torsional spring
k_elem = E·w·t³/(12·l_elem) and a damper d_elem whose rest angle is the curve's turning angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Discretization, discretize, make_curve
from ..params import HopperParams


@dataclass(frozen=True)
class ChainBeam:
    """A beam as a chain of rigid segments, from the foot (segment 0) to the head.

    Segment i starts at joint i, which lies ``lengths[i-1]`` along segment i-1 (joint 0 at the
    foot's middle). Its rest angle relative to its parent is ``rest_angles[i]`` [rad]; the joint's
    spring ``stiffness[i]`` [N·m/rad] and damper ``damping[i]`` [N·m·s/rad] act on the deviation.
    """

    lengths: np.ndarray  # segment lengths [m]
    masses: np.ndarray  # segment masses [kg], centre of mass at the segment's middle
    inertias: np.ndarray  # segment inertias about their centre, lateral axis [kg·m²]
    stiffness: np.ndarray  # joint stiffnesses [N·m/rad]
    damping: np.ndarray  # joint dampings [N·m·s/rad]
    rest_angles: np.ndarray  # joint rest (turning) angles [rad], first one relative to the foot
    discretization: Discretization

    @property
    def n_segments(self) -> int:
        return len(self.lengths)


def element_stiffness(E: float, width: float, thickness: float, length: float) -> float:
    """k_elem = E·w·t³/(12·l_elem) [N·m/rad] (report Table 2.3, appendix A)."""
    return E * width * thickness**3 / (12.0 * length)


def element_mass(rho: float, width: float, thickness: float, length: float) -> float:
    """m_elem = ρ·l_elem·w·t [kg] (report Table 2.3)."""
    return rho * length * width * thickness


def discretize_design(p: HopperParams) -> Discretization:
    """The design's centre curve cut into ``beam.n_elements`` equal chords, offset at the foot."""
    d = p.design
    curve = make_curve(d.shape, **d.curve_params())
    return discretize(curve, p.beam.n_elements, d.offset_angle,
                      require_even=d.shape in ("ellipse", "circle"))


def rigid_chain(p: HopperParams) -> ChainBeam:
    """The report's rigid chain: one spring per element, at its lower end (also at the foot)."""
    disc = discretize_design(p)
    d, n = p.design, disc.n_elements
    length = disc.element_length
    m = element_mass(d.rho, d.width, d.thickness, length)
    k = element_stiffness(d.E, d.width, d.thickness, length)
    return ChainBeam(
        lengths=np.full(n, length),
        masses=np.full(n, m),
        inertias=np.full(n, m * length**2 / 12.0),
        stiffness=np.full(n, k),
        damping=np.full(n, p.beam.joint_damping_d),
        rest_angles=np.asarray(disc.turning_angles, dtype=float).copy(),
        discretization=disc,
    )
