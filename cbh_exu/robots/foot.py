"""The foot's ground contact, shared by every robot whose ``q[0:3]`` are the foot's x, z, pitch.

The contact points on the foot plate's underside (:class:`ContactPoint`, two or four, with their
discrete :class:`cbh_exu.contact.ContactState`), their kinematics from the foot's pose, and
:class:`FootContact`: the mixin every robot of :mod:`cbh_exu.robots` builds on, holding the
report's law (:mod:`cbh_exu.contact`) inlined as a generalized load on the foot's three
coordinates (or its C++ counterpart :mod:`cbh_exu.robots.contact_symbolic`), the once-per-step
state update and the contact forces [N].
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from .. import contact as cl
from ..contact import ContactPoint
from .contact_symbolic import SymbolicContact

if TYPE_CHECKING:
    from ..params import HopperParams


def foot_contact_points(p: HopperParams) -> list[ContactPoint]:
    """Back and front edge of the foot: 2 points x 2 corners, or 4 points x 1 corner."""
    half = 0.5 * p.foot.length_L
    if p.contact.points == 2:
        return [ContactPoint(-half, 2), ContactPoint(half, 2)]
    return [ContactPoint(-half, 1), ContactPoint(-half, 1), ContactPoint(half, 1),
            ContactPoint(half, 1)]


def foot_points_kinematics(points: list[ContactPoint], q, qt
                           ) -> list[tuple[ContactPoint, float, float, float, float]]:
    """(point, x [m], z [m], vx [m/s], vz [m/s]) of every foot contact point.

    ``q[0:3]``, ``qt[0:3]`` are the foot's (x, z, pitch) and their rates, as in every robot of
    :func:`build_robot`; one cos/sin for all points.
    """
    q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
    u0, u1, u2 = float(qt[0]), float(qt[1]), float(qt[2])
    c, s = math.cos(q2), math.sin(q2)
    return [(pt, q0 + pt.local_x * c, q1 + pt.local_x * s, u0 - pt.local_x * s * u2,
             u1 + pt.local_x * c * u2) for pt in points]

def contact_constants(p: HopperParams) -> tuple[float, ...]:
    """The contact law's constants as the inlined user function uses them (negated once: exact)."""
    pc = p.contact
    return (-pc.k_z, pc.d_z, pc.stickyness, -pc.mu_slide, -pc.k_xy, pc.d_xy)

class FootContact:
    """The ground contact of a robot whose ``q[0:3]`` are the foot's x, z, pitch (reference 0).

    Shared by every robot (the chain formulations :class:`~cbh_exu.robots.chain_tree.Robot` and
    :class:`~cbh_exu.robots.chain_bodies.BodyChainRobot`, and
    :class:`~cbh_exu.robots.ancf.AncfRobot`): the contact points and their states, the inlined
    generalized contact load on the foot's three coordinates (:meth:`contact_user_function`) or
    its symbolic (C++) counterpart, the per-step state update and the contact forces. Subclasses
    set ``p``, ``points``, ``mbs`` and ``n``,
    build their items and call :meth:`_init_contact`.
    """

    p: HopperParams
    points: list[ContactPoint]
    mbs: exu.MainSystem
    n: int
    foot: int  # the foot body and its node (robots whose foot is a body)
    foot_node: int

    def _init_contact(self, n_force: int) -> None:
        self._force = np.zeros(n_force)  # returned by the contact function (entries 3.. stay 0)
        self._zero_force = np.zeros(n_force)
        self._contact_consts = contact_constants(self.p)
        self.symbolic_contact = None
        if self.p.contact.backend == "symbolic":  # C++-evaluated contact connectors, same law
            self.symbolic_contact = SymbolicContact(self)
        else:
            self._add_contact_load()

    def _add_contact_load(self) -> None:
        """Register :meth:`contact_user_function` as a generalized load on the foot coordinates:
        here on the foot body's node ``foot_node`` (x, z, φ); the kinematic tree overrides it."""
        self.contact_object = self.mbs.AddObject(eii.ObjectGenericODE2(
            nodeNumbers=[self.foot_node], forceUserFunction=self.contact_user_function,
            visualization=eii.VObjectGenericODE2(show=False)))

    def foot_marker(self, local_x: float) -> int:
        """A position marker at ``local_x`` on the foot plate's underside (symbolic contact):
        here on the foot body ``foot``; the kinematic tree overrides it."""
        return self.mbs.AddMarker(eii.MarkerBodyPosition(
            bodyNumber=self.foot, localPosition=[float(local_x), 0.0, 0.0],
            visualization=eii.VMarkerBodyPosition(show=False)))

    def points_kinematics(self, q, qt) -> list[tuple[ContactPoint, float, float, float, float]]:
        """(point, x, z, vx, vz) of every contact point: :func:`foot_points_kinematics`."""
        return foot_points_kinematics(self.points, q, qt)

    def contact_forces(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float]]:
        """(F_x, F_z) [N] of every contact point for the current frozen states."""
        pc = self.p.contact
        out = []
        for pt, x, z, vx, vz in self.points_kinematics(q, qt):
            fx, fz = cl.force(x, z, vx, vz, pt.state, pc)
            out.append((pt.corners * fx, pt.corners * fz))
        return out

    def contact_user_function(self, mbs, t, itemNumber, q, q_t):  # noqa: N803 (Exudyn's names)
        """Generalized contact load: :func:`cbh_exu.contact.force` inlined, operation for operation.

        Same products and sums in the same order as ``cl.force`` (constants negated once, which
        is exact), so the load is bitwise that of the reference law; it skips the tangential
        terms of points that are not in stance and returns the shared zero vector when no point
        is in stance (the solver copies the returned vector).
        """
        q1 = q[1]
        s = math.sin(q[2])
        c = None
        f0 = f1 = f2 = 0.0
        active = False
        nkz, dz, stk, nmu, nkxy, dxy = self._contact_consts
        for pt in self.points:
            lx = pt.local_x
            z = q1 + lx * s
            st = pt.state
            if not (z < 0.0 or (st.stance and z < stk)):
                continue
            if c is None:
                c = math.cos(q[2])
            fz = nkz * z - dz * (q_t[1] + lx * c * q_t[2])
            if not fz > 0.0:
                fz = 0.0
            if st.sliding:
                fx = nmu * fz * st.slide_dir
            else:
                fx = nkxy * ((q[0] + lx * c) - st.anchor_x) - dxy * (q_t[0] - lx * s * q_t[2])
            n = pt.corners
            fx *= n
            fz *= n
            f0 += fx
            f1 += fz
            f2 += lx * (c * fz - s * fx)
            active = True
        if not active:
            return self._zero_force
        f = self._force
        f[0] = f0
        f[1] = f1
        f[2] = f2
        return f

    def update_contact_states(self, q: np.ndarray, qt: np.ndarray) -> None:
        """Advance every contact point's state machine (once per accepted step)."""
        self.step_contact(q, qt)

    def step_contact(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float, int]]:
        """:meth:`update_contact_states`, returning (F_x [N], F_z [N], state code) of every point
        for its new state (what the recorder stores), from one evaluation of the kinematics."""
        pc = self.p.contact
        out = []
        for pt, x, z, vx, vz in self.points_kinematics(q, qt):
            st = cl.update_state(x, z, vx, vz, pt.state, pc)
            pt.state = st
            fx, fz = cl.force(x, z, vx, vz, st, pc)
            out.append((pt.corners * fx, pt.corners * fz, st.code))
        if self.symbolic_contact is not None:
            self.symbolic_contact.set_states(self.points)
        return out

    def reset_contact_states(self, q: np.ndarray) -> None:
        """Initial contact states: airborne, anchored where each point is."""
        for pt, x, _, _, _ in self.points_kinematics(q, np.zeros(self.n)):
            pt.state = cl.ContactState(False, False, x)
        if self.symbolic_contact is not None:
            self.symbolic_contact.set_states(self.points)

    def foot_outputs(self, q: np.ndarray, qt: np.ndarray) -> dict[str, float]:
        """The foot's signals of one state (the FMU's outputs, :data:`cbh_exu.simulation.
        recording.SIGNALS`): ``foot_x``, ``foot_z`` [m], ``foot_pitch`` [rad] and
        ``forward_speed`` [m/s], read from ``q[0:3]``, ``qt[0]`` (no lateral signals: the
        plane has none)."""
        return {"foot_x": float(q[0]), "foot_z": float(q[1]), "foot_pitch": float(q[2]),
                "forward_speed": float(qt[0])}

    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """Head centre x, z [m] and the rotor's angle [rad] and speed [rad/s] relative to the head
        (``kinematics`` keys ``head``, ``rotor_rel_angle``, ``rotor_rel_omega``) of one state."""
        kin = self.kinematics(q, qt)
        return (float(kin["head"][0, 0]), float(kin["head"][0, 1]),
                float(np.ravel(kin["rotor_rel_angle"])[0]),
                float(np.ravel(kin["rotor_rel_omega"])[0]))

    def static_placement(self, q: np.ndarray, states: list, target: FootContact
                         ) -> tuple[np.ndarray, list]:
        """This robot's static solution ``q`` and contact ``states`` as the coordinates and
        states of ``target`` (built from the same parameters): as they are (a planar robot is
        its own static twin; the spatial robot's twin maps them)."""
        return q, states

    def hold_rotor(self) -> int:
        """Hold the rotor at its angle relative to the head (a coordinate constraint between the
        head's and the rotor's rotation; both measure displacements from the reference, so the
        initial relative angle ``head.initial_angle`` is kept): for a static solve with the
        rotor at rest (:func:`cbh_exu.simulation.start.static_equilibrium`). Here for robots whose
        head and rotor are rigid-body nodes ``head_node``, ``rotor_node``; returns the
        constraint."""
        mbs = self.mbs
        m0 = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.head_node, coordinate=2))
        m1 = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.rotor_node, coordinate=2))
        return mbs.AddObject(eii.CoordinateConstraint(
            markerNumbers=[m0, m1], visualization=eii.VCoordinateConstraint(show=False)))

    def _head_rotor_at(self, ih: int, ir: int, q: np.ndarray, qt: np.ndarray
                       ) -> tuple[float, float, float, float]:
        """:meth:`head_rotor` for robots whose head and rotor are rigid-body nodes (x, z, φ) at
        coordinate indices ``ih``, ``ir`` (displacements from :attr:`q_ref`): no kinematics pass."""
        r = self.q_ref
        rel = (r[ir + 2] + q[ir + 2]) - (r[ih + 2] + q[ih + 2]) - self.p.head.initial_angle
        return (float(r[ih] + q[ih]), float(r[ih + 1] + q[ih + 1]), float(rel),
                float(qt[ir + 2] - qt[ih + 2]))
