"""The ground contact of the spatial robot: the report's law at the foot's four corners in 3-D.

The foot plate's four corners (:class:`CornerPoint`: local x along the foot, local y across it,
each one corner) carry the law of :func:`cbh_exu.contact.force_3d` and
:func:`cbh_exu.contact.update_state_3d` with its discrete state
:class:`cbh_exu.contact.SpatialContactState`: the normal spring-damper and, in the ground plane,
the 2-D stick spring to an anchor or Coulomb sliding opposite the 2-D sliding velocity.
:class:`SpatialFootContact` is the mixin of the spatial robot (:mod:`cbh_exu.robots.spatial`)
that holds it, as :class:`cbh_exu.robots.foot.FootContact` holds the planar law:

- the Python reference: :meth:`SpatialFootContact.contact_user_function`, the law inlined as the
  ``forceUserFunction`` of one ``ObjectGenericODE2`` on the foot's rigid-body node (force and
  torque of all four corners in one call, from the node's coordinates: no marker calls), operation
  for operation :func:`~cbh_exu.contact.force_3d`;
- the C++ path (``contact.backend = symbolic``):
  :class:`cbh_exu.robots.contact_symbolic.SpatialSymbolicContact`, one Cartesian connector per
  corner;
- the once-per-step state update (:meth:`SpatialFootContact.step_contact`), the reset and the
  contact forces; :attr:`SpatialFootContact.contact_law` tells the event update
  (:mod:`cbh_exu.contact_update`) which law the kinematics of :meth:`points_kinematics` belong to.

Frames: the report's axes for the law (x forward, y lateral to the left, z up); the Exudyn system
is x forward, Y up, Z = −y (:mod:`cbh_exu.robots.spatial`). The foot's node is an Exudyn Lie-group
rigid-body node at the foot's middle (underside of the plate): coordinates (X, Y, Z, rotation
vector ν), velocities (Ẋ, Ẏ, Ż, ω in the foot's frame); a generalized force on its rotation
coordinates is a torque in the foot's frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from .. import contact as cl

if TYPE_CHECKING:
    from ..params import HopperParams


@dataclass
class CornerPoint:
    """A foot corner on the plate's underside: local x [m] (forward), local y [m] (left) and its
    discrete state. ``corners`` = 1 (the interface of :class:`cbh_exu.robots.foot.ContactPoint`:
    forces are per corner)."""

    local_x: float
    local_y: float
    corners: int = 1
    state: cl.SpatialContactState = field(default_factory=cl.SpatialContactState)


def foot_corners(p: HopperParams) -> list[CornerPoint]:
    """The four corners: back left, back right, front left, front right (mirror pairs next to
    each other, so that a symmetric robot's torques cancel exactly)."""
    hl, hw = 0.5 * p.foot.length_L, 0.5 * p.foot.width_W
    return [CornerPoint(-hl, hw), CornerPoint(-hl, -hw), CornerPoint(hl, hw), CornerPoint(hl, -hw)]


def rotation_matrix(n0: float, n1: float, n2: float) -> tuple[float, ...]:
    """The rotation matrix (row by row, 9 floats) of the rotation vector (n0, n1, n2) [rad]
    (Rodrigues, with 1 − cos θ = 2·sin²(θ/2) free of cancellation). A rotation about one
    coordinate axis has exact zeros off its plane."""
    th2 = n0 * n0 + n1 * n1 + n2 * n2
    if th2 == 0.0:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    th = math.sqrt(th2)
    a = math.sin(th) / th
    h = math.sin(0.5 * th)
    b = 2.0 * h * h / th2
    return (1.0 + b * (n0 * n0 - th2), -a * n2 + b * n0 * n1, a * n1 + b * n0 * n2,
            a * n2 + b * n0 * n1, 1.0 + b * (n1 * n1 - th2), -a * n0 + b * n1 * n2,
            -a * n1 + b * n0 * n2, a * n0 + b * n1 * n2, 1.0 + b * (n2 * n2 - th2))


#: [m, rad, m/s, rad/s] central-difference step of :meth:`SpatialFootContact.contact_jacobian`
JACOBIAN_STEP = 1e-7


class SpatialFootContact:
    """The four-corner ground contact of the spatial robot (module doc). Subclasses set ``p``,
    ``points``, ``mbs``, ``n``, ``foot`` and ``foot_node``, build their items and call
    :meth:`_init_contact`."""

    p: HopperParams
    points: list[CornerPoint]
    mbs: exu.MainSystem
    n: int
    foot: int
    foot_node: int
    #: the law of :meth:`points_kinematics`' tuples, for :mod:`cbh_exu.contact_update`
    contact_law = cl.SpatialLaw

    def _init_contact(self) -> None:
        pc = self.p.contact
        # the constants as the inlined function uses them (negated once: exact)
        self._consts = (-pc.k_z, pc.d_z, pc.stickyness, -pc.mu_slide, -pc.k_xy, pc.d_xy)
        self._force = np.zeros(6)
        self._zero_force = np.zeros(6)
        # corner offsets in the foot node's frame (X forward, Y up, Z = -y)
        self._corners = [(pt.local_x, -pt.local_y) for pt in self.points]
        self._corner_list = [(pt, lx, lz) for pt, (lx, lz) in zip(self.points, self._corners,
                                                                   strict=True)]
        self.symbolic_contact = None
        if pc.backend == "symbolic":
            from .contact_symbolic import SpatialSymbolicContact

            self.symbolic_contact = SpatialSymbolicContact(self)
        else:
            self.contact_object = self.mbs.AddObject(eii.ObjectGenericODE2(
                nodeNumbers=[self.foot_node], forceUserFunction=self.contact_user_function,
                visualization=eii.VObjectGenericODE2(show=False)))

    def foot_marker(self, local_x: float, local_y: float = 0.0) -> int:
        """A position marker on the foot plate's underside at local x [m] (forward) and y [m]
        (left) (the symbolic contact's corners)."""
        return self.mbs.AddMarker(eii.MarkerBodyPosition(
            bodyNumber=self.foot, localPosition=[float(local_x), 0.0, -float(local_y)],
            visualization=eii.VMarkerBodyPosition(show=False)))

    # -- kinematics of the corners ----------------------------------------------------------
    def points_kinematics(self, q, qt) -> list[tuple]:
        """(point, x, y, z [m], vx, vy, vz [m/s]) of every corner in the report's axes (x
        forward, y left, z up), from the foot node's coordinates ``q[0:6]``, ``qt[0:6]``: the
        offset r = R·l and the velocity v + (R·ω) × r (ω in the foot's frame)."""
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_matrix(
            float(q[3]), float(q[4]), float(q[5]))
        p0, p1, p2 = float(q[0]), float(q[1]), float(q[2])
        u0, u1, u2 = float(qt[0]), float(qt[1]), float(qt[2])
        w0, w1, w2 = float(qt[3]), float(qt[4]), float(qt[5])
        g0 = r00 * w0 + r01 * w1 + r02 * w2
        g1 = r10 * w0 + r11 * w1 + r12 * w2
        g2 = r20 * w0 + r21 * w1 + r22 * w2
        out = []
        for pt, lx, lz in self._corner_list:
            a0 = r00 * lx + r02 * lz
            a1 = r10 * lx + r12 * lz
            a2 = r20 * lx + r22 * lz
            out.append((pt, p0 + a0, -(p2 + a2), p1 + a1, u0 + (g1 * a2 - g2 * a1),
                        -(u2 + (g0 * a1 - g1 * a0)), u1 + (g2 * a0 - g0 * a2)))
        return out

    # -- the Python reference load -----------------------------------------------------------
    def contact_user_function(self, mbs, t, itemNumber, q, q_t):  # noqa: N803 (Exudyn's names)
        """Generalized contact load on the foot node: force (X, Y, Z) and torque in the foot's
        frame of the four corners, :func:`cbh_exu.contact.force_3d` inlined (the same force
        expressions; the corner kinematics as in :meth:`points_kinematics`, from the world-frame
        offsets r = R·l and velocities v + (R·ω) × r). Airborne corners are skipped after their
        height; no corner in stance returns the shared zero vector."""
        nkz, dz, stk, nmu, nkxy, dxy = self._consts
        p0, p1, p2, n0, n1, n2 = q  # Exudyn passes lists (Python floats)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_matrix(n0, n1, n2)
        f0 = f1 = f2 = t0 = t1 = t2 = 0.0
        g = None
        for pt, lx, lz in self._corner_list:
            a1 = r10 * lx + r12 * lz  # the corner's offset in the world frame, height
            z = p1 + a1
            st = pt.state
            if not (z < 0.0 or (st.stance and z < stk)):
                continue
            if g is None:  # the foot's velocity and world-frame angular velocity
                u0, u1, u2, w0, w1, w2 = q_t
                g = (r00 * w0 + r01 * w1 + r02 * w2, r10 * w0 + r11 * w1 + r12 * w2,
                     r20 * w0 + r21 * w1 + r22 * w2)
            a0 = r00 * lx + r02 * lz
            a2 = r20 * lx + r22 * lz
            g0, g1, g2 = g
            fz = nkz * z - dz * (u1 + (g2 * a0 - g0 * a2))
            if not fz > 0.0:
                fz = 0.0
            if st.sliding:
                ux, uy = st.slide_dir
                fx = nmu * fz * ux
                fy = nmu * fz * uy
            else:
                fx = nkxy * ((p0 + a0) - st.anchor_x) - dxy * (u0 + (g1 * a2 - g2 * a1))
                fy = nkxy * (-(p2 + a2) - st.anchor_y) - dxy * -(u2 + (g0 * a1 - g1 * a0))
            fzz = -fy  # Exudyn's Z force
            f0 += fx
            f1 += fz
            f2 += fzz
            t0 += a1 * fzz - a2 * fz  # world-frame torque r × F about the foot's middle
            t1 += a2 * fx - a0 * fzz
            t2 += a0 * fz - a1 * fx
        if g is None:
            return self._zero_force
        f = self._force
        f[0] = f0
        f[1] = f1
        f[2] = f2
        f[3] = r00 * t0 + r10 * t1 + r20 * t2  # in the foot's frame: Rᵀ·τ
        f[4] = r01 * t0 + r11 * t1 + r21 * t2
        f[5] = r02 * t0 + r12 * t1 + r22 * t2
        return f

    def contact_jacobian(self, mbs, t, itemNumber, q, q_t, fODE2, fODE2_t):  # noqa: N803
        """Exudyn's ``jacobianUserFunction`` of the contact load (:meth:`contact_user_function`):
        −fODE2·∂f/∂q − fODE2_t·∂f/∂q̇ (6 × 6) by central differences of the law for the frozen
        states (h = :data:`JACOBIAN_STEP`). Why: Exudyn's own numerical differentiation of a
        user-function load does not see a Lie-group node's rotation coordinates (their columns
        come out 0: no pitch, roll or yaw stiffness of the contact), which leaves a static solve
        of the robot on the ground singular (the static twin of
        :meth:`cbh_exu.robots.spatial.SpatialChainRobot.static_twin` uses it). The rotation
        columns are derivatives by the rotation vector, which is the foot's small-angle attitude
        (the foot stands within milliradians of its reference)."""
        q0 = [float(v) for v in q]
        v0 = [float(v) for v in q_t]
        jac = np.zeros((6, 6))
        h = JACOBIAN_STEP
        for scale, base, other, is_pos in ((fODE2, q0, v0, True), (fODE2_t, v0, q0, False)):
            if scale == 0.0:
                continue
            for j in range(6):
                plus, minus = list(base), list(base)
                plus[j] += h
                minus[j] -= h
                if is_pos:
                    fp = np.array(self.contact_user_function(mbs, t, itemNumber, plus, other))
                    fm = np.array(self.contact_user_function(mbs, t, itemNumber, minus, other))
                else:
                    fp = np.array(self.contact_user_function(mbs, t, itemNumber, other, plus))
                    fm = np.array(self.contact_user_function(mbs, t, itemNumber, other, minus))
                jac[:, j] -= scale * (fp - fm) / (2.0 * h)
        return jac

    # -- states and forces ----------------------------------------------------------------------
    def contact_forces_3d(self, q: np.ndarray, qt: np.ndarray
                          ) -> list[tuple[float, float, float]]:
        """(F_x, F_y, F_z) [N] of every corner for the current frozen states (report's axes)."""
        pc = self.p.contact
        return [cl.force_3d(*k, pt.state, pc) for pt, *k in self.points_kinematics(q, qt)]

    def contact_forces(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float]]:
        """(F_x, F_z) [N] of every corner for the current frozen states (the recorded pair;
        the lateral force: :meth:`contact_forces_3d`)."""
        return [(fx, fz) for fx, _, fz in self.contact_forces_3d(q, qt)]

    def update_contact_states(self, q: np.ndarray, qt: np.ndarray) -> None:
        """Advance every corner's state machine (once per accepted step)."""
        self.step_contact(q, qt)

    def step_contact(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float, int]]:
        """:meth:`update_contact_states`, returning (F_x [N], F_z [N], state code) of every
        corner for its new state (what the recorder stores)."""
        pc = self.p.contact
        out = []
        for pt, *k in self.points_kinematics(q, qt):
            st = cl.update_state_3d(*k, pt.state, pc)
            pt.state = st
            fx, _, fz = cl.force_3d(*k, st, pc)
            out.append((fx, fz, st.code))
        if self.symbolic_contact is not None:
            self.symbolic_contact.set_states(self.points)
        return out

    def reset_contact_states(self, q: np.ndarray) -> None:
        """Initial contact states: airborne, anchored where each corner is."""
        for pt, x, y, *_ in self.points_kinematics(q, np.zeros(self.n)):
            pt.state = cl.SpatialContactState(False, False, x, y)
        if self.symbolic_contact is not None:
            self.symbolic_contact.set_states(self.points)
