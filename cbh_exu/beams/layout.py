"""The design's centre curve split into the elastic beam and the rigid head (one robot, any model).

The report's robot (section 2.1.3, appendix D) is a chain of N = 16 equal chords of the centre
curve; the top one carries the head mass M_top and the rotor axis at its middle. That top element
is a physical part, the head: its length, mass and the rotor's position must not change when a
beam *model* is refined. So the head is fixed by the design, for every ``beam.kind`` and every
``beam.n_elements``:

- the head is the last of ``design.head_n_chords`` (the report's N = 16) equal chords of the
  centre curve: a rigid segment from that chord's start (the *head base*) to the curve's end,
  length l_h, mass M_top + ρ·w·t·l_h (the chord's own beam mass, as in the report's chain),
  inertia about its middle (M_top + ρ·w·t·l_h)·l_h²/12, the rotor axis at its middle;
- the elastic beam is the rest of the curve, from the foot to the head base, clamped to both;
  a beam model with ``beam.n_elements`` = N cuts it into N − 1 elements (N counts the head, as the
  report counts its chain), so the default rigid chain (N = 16) is exactly the report's.

:func:`design_layout` answers where the head and the elastic curve are; the beam builders
(:mod:`~cbh_exu.beams.chain`, :mod:`~cbh_exu.beams.hencky`, :mod:`~cbh_exu.beams.ancf`) use it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import CenterCurve, discretize, make_curve

if TYPE_CHECKING:
    from ..params import Design, HopperParams


@dataclass(frozen=True)
class BeamLayout:
    """Where the elastic beam ends and the rigid head lies (offset angle applied to positions
    and angles; ``elastic`` is the unrotated curve, as :func:`cbh_exu.geometry.discretize` takes
    it)."""

    curve: CenterCurve  # the whole centre curve, foot to head end (unrotated)
    elastic: CenterCurve  # foot -> head base (unrotated)
    head_base: np.ndarray  # (2,) [m] start of the head chord = end of the elastic beam
    head_end: np.ndarray  # (2,) [m] the curve's end
    head_length: float  # l_h [m], the chord length of the head_n_chords discretization
    head_angle: float  # absolute angle of the head chord [rad] (unwrapped, offset included)
    base_tangent_angle: float  # the curve's tangent angle at the head base [rad] (offset incl.)
    offset_angle: float  # [rad]
    head_n_chords: int

    @property
    def head_centre(self) -> np.ndarray:
        """The head's middle (the rotor axis) [m]."""
        return 0.5 * (self.head_base + self.head_end)


def _tangent_angle(curve: CenterCurve, s: float) -> float:
    h = 1e-7
    a, b = (s - h, s) if s >= h else (s, s + h)
    e = curve.point(b) - curve.point(a)
    return float(math.atan2(e[1], e[0]))


def _rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def design_layout(p: HopperParams) -> BeamLayout:
    """The head chord and the elastic curve of the design ``p`` (see the module docstring).

    Computed once per design (the checks, the beam builders and the robot's mass all ask; the
    layout is a frozen value: do not change its arrays)."""
    try:
        return _layout(p.design)
    except TypeError:  # an unhashable field (a list where a tuple belongs): not cached
        return _layout.__wrapped__(p.design)


@functools.lru_cache(maxsize=256)
def _layout(d: Design) -> BeamLayout:
    curve = make_curve(d.shape, **d.curve_params())
    n_h = int(d.head_n_chords)
    disc = discretize(curve, n_h, d.offset_angle)
    s_base = float(disc.node_params[-2])
    rot = _rotation(d.offset_angle)
    return BeamLayout(
        curve=curve, elastic=curve.head_part(s_base),
        head_base=_frozen(disc.nodes[-2]), head_end=_frozen(disc.nodes[-1]),
        head_length=float(disc.element_length),
        head_angle=float(disc.element_angles[-1]),
        base_tangent_angle=float(math.atan2(*(rot @ _unit(curve, s_base))[::-1])),
        offset_angle=float(d.offset_angle), head_n_chords=n_h)


def _frozen(x: np.ndarray) -> np.ndarray:
    a = np.array(x, dtype=float)
    a.flags.writeable = False  # a cached layout is shared: nobody may change it
    return a


def _unit(curve: CenterCurve, s: float) -> np.ndarray:
    ang = _tangent_angle(curve, s)
    return np.array([math.cos(ang), math.sin(ang)])


def head_mass(p: HopperParams, layout: BeamLayout) -> tuple[float, float]:
    """Mass [kg] and inertia about its middle [kg·m²] of the head: M_top plus the head chord's
    own beam mass ρ·w·t·l_h, both spread uniformly along l_h (report Table 2.4)."""
    d = p.design
    m = p.head.mass_top_M + d.rho * d.width * d.thickness * layout.head_length
    return m, m * layout.head_length**2 / 12.0


def wrap(angle: float) -> float:
    """Angle wrapped to [-π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def robot_mass(p: HopperParams, layout: BeamLayout, elastic_length: float) -> float:
    """The robot's mass [kg], the one formula of it: foot M_foot + elastic beam ρ·w·t·(its length
    [m] in the beam model: the chords of a chain, the arc of ANCF) + head (M_top + its chord's
    beam mass, :func:`head_mass`) + rotor and link (M_rot + M_link)."""
    d, h = p.design, p.head
    return float(p.foot.mass_M + d.rho * d.width * d.thickness * elastic_length
                 + head_mass(p, layout)[0] + h.rotor_mass_m + h.link_mass_m)
