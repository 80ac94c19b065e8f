"""The curved beam as Exudyn 2D ANCF cable elements (ObjectANCFCable2D, NodePoint2DSlope1).

Geometry: the elastic curve (the centre curve from the foot to the head base, see
:mod:`cbh_exu.beams.layout`; the head is a rigid body fixed by the design) is cut into
n = ``beam.n_elements`` − 1 elements of equal arc length S/n (not the chain's equal chords); node
j sits at arc length j·S/n with its slope = the curve's unit tangent there (at a polyline corner:
the bisector of the two legs, i.e. the corner is rounded over one element). The whole beam is
rotated by ``design.offset_angle`` about the foot.

Stress-free shape: the reference nodal coordinates *are* the curved shape, and
``strainIsRelativeToReference = 1`` measures axial strain and curvature relative to it, with
``physicsReferenceCurvature = 0``. (Setting a reference curvature as well would count the
pre-curvature twice, see the stack notes.)

Section properties: EI = E·w·t³/12, EA = E·w·t, ρA = ρ·w·t. Bending damping d_b = d_elem·l_16
[N·m²·s] (:func:`cbh_exu.beams.chain.bending_damping`, the same material damping as the Hencky
chain); a small axial damping EA·τ with τ = 1e-6 s damps the (irrelevant, ~10⁵ rad/s) axial modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn.itemInterface as eii
import numpy as np

from ..params import HopperParams
from .chain import bending_damping
from .layout import design_layout

AXIAL_DAMPING_TIME = 1e-6  # τ [s]: axial damping = EA·τ
REDUCED_INTEGRATION = 1  # 1: reduced-order axial-strain integration (less membrane locking)


@dataclass(frozen=True)
class AncfGeometry:
    """Reference configuration of the ANCF beam (offset applied)."""

    positions: np.ndarray  # (N+1, 2) node positions [m], positions[0] = (0, 0)
    slopes: np.ndarray  # (N+1, 2) unit tangents
    element_length: float  # S/N [m]
    arc_length: float  # S [m]

    @property
    def n_elements(self) -> int:
        return len(self.positions) - 1

    @property
    def start_angle(self) -> float:
        return float(math.atan2(self.slopes[0, 1], self.slopes[0, 0]))

    @property
    def end_angle(self) -> float:
        return float(math.atan2(self.slopes[-1, 1], self.slopes[-1, 0]))


@dataclass(frozen=True)
class Section:
    """Cross-section data per unit length."""

    EI: float  # [N·m²]
    EA: float  # [N]
    rhoA: float  # [kg/m]
    bending_damping: float  # [N·m²·s]
    axial_damping: float  # [N·s]


def section(p: HopperParams) -> Section:
    d = p.design
    area = d.width * d.thickness
    ea = d.E * area
    return Section(d.E * d.second_moment_I, ea, d.rho * area, bending_damping(p),
                   ea * AXIAL_DAMPING_TIME)


def ancf_geometry(p: HopperParams, n_elements: int | None = None) -> AncfGeometry:
    """Nodes at equal arc length on the design's elastic curve (foot to head base), unit tangents
    as slopes; ``n_elements`` elements (default ``beam.n_elements`` − 1: N counts the head)."""
    d = p.design
    n = int(n_elements if n_elements is not None else p.beam.n_elements - 1)
    curve = design_layout(p).elastic
    s = np.union1d(np.linspace(0.0, 1.0, 40001), getattr(curve, "_grid", np.array([])))
    pts = curve.point(s)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    total = float(cum[-1])
    targets = np.linspace(0.0, total, n + 1)
    s_nodes = np.interp(targets, cum, s)
    positions = curve.point(s_nodes)
    positions[0] = 0.0
    positions[-1] = curve.end
    ds = 1e-7
    slopes = np.empty_like(positions)
    for j, sj in enumerate(s_nodes):
        # average of the one-sided unit tangents (the bisector at a polyline corner)
        t = np.zeros(2)
        for a, b in ((max(sj - ds, 0.0), sj), (sj, min(sj + ds, 1.0))):
            v = curve.point(b) - curve.point(a)
            nv = np.hypot(*v)
            if b > a and nv > 0:
                t += v / nv
        slopes[j] = t / np.hypot(*t)
    c, sn = math.cos(d.offset_angle), math.sin(d.offset_angle)
    rot = np.array([[c, -sn], [sn, c]])
    positions = positions @ rot.T
    slopes = slopes @ rot.T
    # the curve's arc length (more accurate than the polyline sum) sets the element length
    length = float(getattr(curve, "length", total))
    return AncfGeometry(positions, slopes, length / n, length)


@dataclass
class AncfBeam:
    """Exudyn items of an ANCF beam added to a system."""

    nodes: list[int]
    objects: list[int]
    geometry: AncfGeometry
    section: Section


def add_ancf_beam(mbs, geom: AncfGeometry, sec: Section, gravity: float = 0.0) -> AncfBeam:
    """Add N+1 NodePoint2DSlope1 and N ObjectANCFCable2D (and their weight, if ``gravity``)."""
    nodes = []
    for pos, sl in zip(geom.positions, geom.slopes, strict=True):
        nodes.append(mbs.AddNode(eii.NodePoint2DSlope1(
            referenceCoordinates=[float(pos[0]), float(pos[1]), float(sl[0]), float(sl[1])],
            initialCoordinates=[0.0] * 4, initialVelocities=[0.0] * 4,
            visualization=eii.VNodePoint2DSlope1(show=False))))
    objects = []
    for j in range(geom.n_elements):
        objects.append(mbs.AddObject(eii.ObjectANCFCable2D(
            nodeNumbers=[nodes[j], nodes[j + 1]], length=geom.element_length,
            massPerLength=sec.rhoA, bendingStiffness=sec.EI,
            axialStiffness=sec.EA, bendingDamping=sec.bending_damping,
            axialDamping=sec.axial_damping, referenceCurvature=0.0,
            strainIsRelativeToReference=1.0, useReducedOrderIntegration=REDUCED_INTEGRATION,
            visualization=eii.VObjectANCFCable2D(show=False))))
    if gravity:
        for o in objects:
            m = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=o))
            mbs.AddLoad(eii.LoadMassProportional(markerNumber=m, loadVector=[0.0, -gravity, 0.0]))
    return AncfBeam(nodes, objects, geom, sec)


def hermite_points(pos0, slope0, pos1, slope1, length: float, xi: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation r(ξ), ξ in [0, 1], of one element; inputs (..., 2)."""
    xi = np.asarray(xi, dtype=float)[:, None]
    s1 = 1 - 3 * xi**2 + 2 * xi**3
    s2 = length * (xi - 2 * xi**2 + xi**3)
    s3 = 3 * xi**2 - 2 * xi**3
    s4 = length * (-(xi**2) + xi**3)
    return (s1 * pos0[..., None, :] + s2 * slope0[..., None, :] + s3 * pos1[..., None, :]
            + s4 * slope1[..., None, :])
