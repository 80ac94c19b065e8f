"""Rigid-body chain beams: N rigid elements joined by torsional spring-dampers.

The report's discretization (section 2.1.3, Table 2.3, appendix A): equal chords of length
l_elem on the centre curve, each a rigid element of mass m_elem = ρ·l·w·t and inertia m·l²/12 about
its centre, joined to its predecessor (the first one to the foot) by a torsional spring
k_elem = E·w·t³/(12·l_elem) and a damper d_elem whose rest angle is the curve's turning angle.

The top element is the head, fixed by the design (:mod:`cbh_exu.beams.layout`): with
``beam.n_elements`` = N the elastic curve (foot to head base) is cut into N − 1 equal chords and
the head chord is the N-th segment. At N = ``design.head_n_chords`` = 16 this is the report's chain
(the first 15 of its 16 equal chords and the top one; geometry equal to round-off, ~1e-15 m).
As N grows the report's chain converges (first order) to the elastic beam clamped to the head:
the spring at the head joint, k = E·I/l_elem like every other, stiffens without bound.
Joint damping follows the bending damping d_b = d_elem·l_16 (:func:`bending_damping`), so
d_i = d_b·k_i/(E·I) = d_elem·l_16/l_elem: exactly d_elem at the report's N, and the same material
damping at any N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Discretization, discretize
from ..params import HopperParams
from .layout import BeamLayout, design_layout, wrap


@dataclass(frozen=True)
class ChainBeam:
    """A beam as a chain of rigid segments, from the foot (segment 0) to the head (the last).

    Segment i starts at joint i, which lies ``lengths[i-1]`` along segment i-1 (joint 0 at the
    foot's middle). Its rest angle relative to its parent is ``rest_angles[i]`` [rad]; the joint's
    spring ``stiffness[i]`` [N·m/rad] and damper ``damping[i]`` [N·m·s/rad] act on the deviation.
    The last segment is the rigid head (length l_h, its chord's beam mass; the robot adds M_top);
    ``discretization`` is the elastic curve's (N − 1 chords).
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

    @property
    def beam_end_segment(self) -> int:
        """Index of the segment whose far end is the elastic beam's end (the head base)."""
        return self.n_segments - 2


def element_stiffness(E: float, width: float, thickness: float, length: float) -> float:
    """k_elem = E·w·t³/(12·l_elem) [N·m/rad] (report Table 2.3, appendix A)."""
    return E * width * thickness**3 / (12.0 * length)


def element_mass(rho: float, width: float, thickness: float, length: float) -> float:
    """m_elem = ρ·l_elem·w·t [kg] (report Table 2.3)."""
    return rho * length * width * thickness


def discretize_design(p: HopperParams, layout: BeamLayout | None = None) -> Discretization:
    """The design's elastic curve (foot to head base) cut into ``beam.n_elements`` − 1 equal
    chords, offset at the foot."""
    layout = layout if layout is not None else design_layout(p)
    return discretize(layout.elastic, p.beam.n_elements - 1, p.design.offset_angle)


def bending_damping(p: HopperParams, layout: BeamLayout | None = None) -> float:
    """Bending (Kelvin–Voigt) damping d_b = d_elem·l_h [N·m²·s]: the report's joint damping d_elem
    read at the report's chord length l_h (``design.head_n_chords`` = 16 chords); shared by every
    beam model."""
    layout = layout if layout is not None else design_layout(p)
    return p.beam.joint_damping_d * layout.head_length


def chain_with_head(p: HopperParams, disc: Discretization, layout: BeamLayout,
                    stiffness: np.ndarray) -> ChainBeam:
    """The elastic chords of ``disc`` and the head segment, with the joint springs ``stiffness``
    (N values: joint 0 at the foot … joint N−1 between the last chord and the head)."""
    d, n = p.design, disc.n_elements
    length, l_h = disc.element_length, layout.head_length
    m = element_mass(d.rho, d.width, d.thickness, length)
    m_h = element_mass(d.rho, d.width, d.thickness, l_h)
    ei = d.E * d.second_moment_I
    head_rest = wrap(layout.head_angle - float(disc.element_angles[-1]))
    return ChainBeam(
        lengths=np.append(np.full(n, length), l_h),
        masses=np.append(np.full(n, m), m_h),
        inertias=np.append(np.full(n, m * length**2 / 12.0), m_h * l_h**2 / 12.0),
        stiffness=np.asarray(stiffness, dtype=float),
        damping=bending_damping(p, layout) * np.asarray(stiffness, dtype=float) / ei,
        rest_angles=np.append(np.asarray(disc.turning_angles, dtype=float), head_rest),
        discretization=disc,
    )


def rigid_chain(p: HopperParams) -> ChainBeam:
    """The report's rigid chain: one spring k = E·I/l_elem per element, at its lower end (also at
    the foot and below the head)."""
    layout = design_layout(p)
    disc = discretize_design(p, layout)
    d = p.design
    k = element_stiffness(d.E, d.width, d.thickness, disc.element_length)
    return chain_with_head(p, disc, layout, np.full(disc.n_elements + 1, k))


def chain_beam(p: HopperParams) -> ChainBeam:
    """The chain of ``beam.kind`` (rigid_chain: the report's; hencky_chain: the convergent one)."""
    if p.beam.kind == "rigid_chain":
        return rigid_chain(p)
    if p.beam.kind == "hencky_chain":
        from .hencky import hencky_chain

        return hencky_chain(p)
    raise ValueError(f"beam.kind '{p.beam.kind}' is not a chain (allowed: rigid_chain,"
                     " hencky_chain)")
