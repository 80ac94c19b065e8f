"""The chain hopper as 2D rigid bodies and joints in redundant coordinates (formulation bodies).

Same physics, interface and beam (:class:`~cbh_exu.beams.chain.ChainBeam`) as the kinematic tree
:class:`cbh_exu.robots.chain_tree.Robot`, different coordinates, faster than the tree (timings
of ``bench/bench_formulation.py``: bench/RESULTS.md, section "Chain formulation: bodies vs tree"):

- foot, every chain segment and the rotor (rotor + link, node at its centre of mass) are
  ``ObjectRigidBody2D`` bodies with constant mass matrices; the head mass M_top sits on the top
  segment (mass and inertia M_top·l²/12, as in the tree); gravity is ``LoadMassProportional``;
- neighbouring segments (the first one and the foot) are joined by ``ObjectJointRevolute2D`` at
  the segment ends, the rotor by one at the top segment's middle (index-3 constraints);
- joint springs/dampers are ``ObjectConnectorCoordinateSpringDamper`` on the rotation coordinates
  of neighbouring bodies: each body's reference rotation is its rest absolute angle, so the
  connector's offset 0 is the rest turning angle and the spring acts on the tree's β_i;
- the rotor's P speed controller T = k_ctrl·(ω_des − ω_rel) is an
  ``ObjectConnectorCoordinateSpringDamperExt`` (stiffness 0, damping k_ctrl, velocity offset
  ω_des), as in :mod:`cbh_exu.robots.ancf`;
- the ground contact is the same inlined law as the tree's
  (:meth:`cbh_exu.robots.foot.FootContact.contact_user_function`) as the ``forceUserFunction``
  of an ``ObjectGenericODE2`` on the foot node: one Python call per residual evaluation with the
  foot's x, z, pitch, no marker calls; ``contact.backend = symbolic`` uses the C++ connectors of
  :mod:`cbh_exu.robots.contact_symbolic` on foot-body position markers instead.

Coordinates ``q`` (Exudyn's ODE2 coordinates, displacements from the reference
:attr:`BodyChainRobot.q_ref`): foot (x, z, φ) [0:3] (reference 0, so ``q[0:3]`` is the foot pose as
in the tree), segment i (x, z, θ) of its centre [3+3i : 6+3i], rotor (x, z, φ) of its centre of
mass last. Solver: sparse LU (EigenSparse) and the constant mass matrix reused
(:meth:`BodyChainRobot.adjust_settings`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from .chain_base import FootContactRobot
from .parts import rotor_properties

if TYPE_CHECKING:
    from ..beams.chain import ChainBeam
    from ..params import HopperParams


class BodyChainRobot(FootContactRobot):
    """One chain hopper as rigid bodies + joints; the interface of
    :class:`cbh_exu.robots.chain_tree.Robot`."""

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None):
        super().__init__(p, beam)
        n_seg = self.beam.n_segments
        self.i_beam = 3  # segment i: q[3 + 3i : 6 + 3i]
        self.i_rotor = 3 + 3 * n_seg  # rotor: q[i_rotor : i_rotor + 3]
        self.n = self.i_rotor + 3
        self._build()

    # ----------------------------------------------------------------------------------------
    def _body(self, ref, mass: float, inertia: float, v0=(0.0, 0.0, 0.0)) -> tuple[int, int]:
        mbs = self.mbs
        node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[float(c) for c in ref],
                                               initialVelocities=[float(c) for c in v0],
                                               visualization=eii.VNodeRigidBody2D(show=False)))
        body = mbs.AddObject(eii.ObjectRigidBody2D(
            nodeNumber=node, mass=float(mass), inertia=float(inertia),
            visualization=eii.VObjectRigidBody2D(show=False)))
        m = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=m,
                                             loadVector=[0.0, -self.p.sim.gravity_g, 0.0]))
        return node, body

    def _pos_marker(self, body: int, x: float) -> int:
        return self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body,
                                                         localPosition=[float(x), 0.0, 0.0]))

    def _rot_marker(self, node: int) -> int:
        return self.mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=2))

    def _build(self) -> None:
        p, b, mbs = self.p, self.beam, self.mbs
        n_seg = b.n_segments
        self.foot_node, self.foot = self._body([0.0, 0.0, 0.0], p.foot.mass_M,
                                               p.foot.pitch_inertia)
        self.theta_ref = np.cumsum(b.rest_angles)  # rest absolute angles (foot pitch 0)
        q_ref = [0.0, 0.0, 0.0]
        self.seg_nodes, self.seg_bodies, self.springs = [], [], []
        start = np.zeros(2)
        prev_body, prev_node, prev_x = self.foot, self.foot_node, 0.0
        for i in range(n_seg):
            li, th = float(b.lengths[i]), float(self.theta_ref[i])
            e = np.array([math.cos(th), math.sin(th)])
            com = start + 0.5 * li * e
            m, inertia = b.masses[i], b.inertias[i]
            if i == n_seg - 1:  # the head mass M_top, distributed on the top element
                m = m + p.head.mass_top_M
                inertia = inertia + p.head.mass_top_M * li**2 / 12.0
            node, body = self._body([com[0], com[1], th], m, inertia)
            q_ref += [com[0], com[1], th]
            mbs.AddObject(eii.ObjectJointRevolute2D(
                markerNumbers=[self._pos_marker(prev_body, prev_x),
                               self._pos_marker(body, -0.5 * li)],
                visualization=eii.VObjectJointRevolute2D(show=False)))
            self.springs.append(mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(
                markerNumbers=[self._rot_marker(prev_node), self._rot_marker(node)],
                stiffness=float(b.stiffness[i]), damping=float(b.damping[i]), offset=0.0,
                visualization=eii.VObjectConnectorCoordinateSpringDamper(show=False))))
            self.seg_nodes.append(node)
            self.seg_bodies.append(body)
            prev_body, prev_node, prev_x = body, node, 0.5 * li
            start = start + li * e
        self.head_node, self.head = prev_node, prev_body

        h = p.head
        m_rot, c_rot, i_rot = rotor_properties(p)
        head = np.array(q_ref[-3:-1])
        ang = float(self.theta_ref[-1]) + h.initial_angle
        er = np.array([math.cos(ang), math.sin(ang)])
        w0 = h.direction * h.initial_speed
        rc = head + c_rot * er
        self.rotor_node, self.rotor = self._body(
            [rc[0], rc[1], ang], m_rot, i_rot, (-w0 * c_rot * er[1], w0 * c_rot * er[0], w0))
        q_ref += [rc[0], rc[1], ang]
        self.rotor_joint = mbs.AddObject(eii.ObjectJointRevolute2D(
            markerNumbers=[self._pos_marker(self.head, 0.0), self._pos_marker(self.rotor, -c_rot)],
            visualization=eii.VObjectJointRevolute2D(show=False)))
        self.motor = mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamperExt(
            markerNumbers=[self._rot_marker(self.head_node), self._rot_marker(self.rotor_node)],
            stiffness=0.0, damping=h.gain_k_ctrl, velocityOffset=h.direction * p.design.omega,
            visualization=eii.VObjectConnectorCoordinateSpringDamperExt(show=False)))
        self.q_ref = np.asarray(q_ref, dtype=float)
        assert len(self.q_ref) == self.n
        self._init_contact(3)

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (magnitude; ``head.direction`` gives the sense)."""
        self.mbs.SetObjectParameter(self.motor, "velocityOffset",
                                    self.p.head.direction * float(omega))

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:
        """Sparse LU and the constant mass matrix reused (dense LU is slower: bench/RESULTS.md,
        section "Chain formulation: bodies vs tree")."""
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        ss.timeIntegration.reuseConstantMassMatrix = True

    # ----------------------------------------------------------------------------------------
    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """:meth:`~cbh_exu.robots.foot.FootContact.head_rotor` from the top segment and rotor
        nodes."""
        return self._head_rotor_at(self.i_rotor - 3, self.i_rotor, q, qt)

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """The keys and meanings of :meth:`cbh_exu.robots.chain_tree.Robot.kinematics` for samples
        (T, n).

        Positions come from the bodies' coordinates (reference + displacement): segment centres
        and absolute angles are node coordinates; ``nodes`` (T, N+1, 2) are the joint points
        (segment start points and the top segment's far end); the head is the top segment's
        centre; the rotor's centre of mass is the rotor node.
        """
        q = np.atleast_2d(q)
        qt = np.atleast_2d(qt)
        b = self.beam
        n_seg = b.n_segments
        x = q + self.q_ref[None, :]
        seg = x[:, self.i_beam:self.i_rotor].reshape(-1, n_seg, 3)
        seg_v = qt[:, self.i_beam:self.i_rotor].reshape(-1, n_seg, 3)
        com, ang = seg[..., :2], seg[..., 2]
        com_v, om = seg_v[..., :2], seg_v[..., 2]
        half = 0.5 * b.lengths[None, :, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        nodes = np.concatenate([com - half, com[:, -1:] + half[:, -1:]], axis=1)
        rot, rot_v = x[:, self.i_rotor:], qt[:, self.i_rotor:]
        r_ang, r_om = rot[:, 2], rot_v[:, 2]
        head, head_v = com[:, -1], com_v[:, -1]
        er = np.stack([np.cos(r_ang), np.sin(r_ang)], axis=-1)
        return {
            "foot": x[:, 0:3], "foot_v": qt[:, 0:3],
            "rotor_rel_angle": r_ang - ang[:, -1] - self.p.head.initial_angle,
            "rotor_rel_omega": r_om - om[:, -1],
            "nodes": nodes, "angles": ang, "omegas": om, "com": com, "com_v": com_v,
            "head": head, "head_v": head_v,
            "rotor": head + self.p.head.rotor_radius_r * er,
            "rotor_com": rot[:, :2], "rotor_com_v": rot_v[:, :2],
            "rotor_abs_angle": r_ang, "rotor_abs_omega": r_om, "n_segments": np.array(n_seg),
        }
