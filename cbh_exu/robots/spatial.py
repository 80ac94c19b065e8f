"""The spatial hopper (``robot.kind = spatial``): foot, chain, head and rotor as 3-D rigid bodies.

The same physical robot as the planar chain robots (:mod:`cbh_exu.robots.chain_bodies`,
``chain_tree``: same masses, pitch inertias, joint springs and dampers, contact law and
controller), with the lateral coordinate, roll and yaw the plane leaves out, as in the report's
SimMechanics model (section 2.1, appendix C):

- **Frames.** Exudyn's X is the report's x (forward), Exudyn's Y the report's z (up), Exudyn's Z
  = −y (the report's y is lateral, to the left); gravity −g·Y. A symmetric robot moves in the
  X-Y plane exactly as the planar one (whose Exudyn plane that is). Angles: pitch about the
  lateral axis, + counter-clockwise in the (x right, z up) view as in the plane; yaw about the
  vertical, + counter-clockwise seen from above (toward +y); roll about the forward axis, + left
  side up.
- **Bodies.** Every part is an ``ObjectRigidBody`` on a Lie-group node (``NodeRigidBodyRotVecLG``:
  position and rotation vector, velocities in the body frame): no singular attitude (a Tait-Bryan
  node would be singular at ±90° of one angle, a turning robot passes every yaw) and a constant
  mass matrix (diag(m, m, m, J) for a body whose centre of mass is its node), which the solver
  reuses. Inertia tensors (principal, about the centre of mass): foot
  :attr:`cbh_exu.params.Foot.inertia_tensor` (the report's tensor of Table 2.2 read in its y-up
  frame); a chain element the report's I_elem = m·diag(0, l², l²)/12 of Table 2.3 (axes: chord,
  in-plane normal, lateral) with the chord entry that the report sets to 0 taken as the strip's
  m·(w² + t²)/12 (a massless torsion would leave the mass matrix singular); the head (Table 2.4)
  its chord's element tensor plus M_top·diag(0, l², l²)/12; the rotor (point mass + link)
  J_rot about every axis (:func:`rotor_inertia`: the report's 0 about the radial axis made the
  integrator diverge). The pitch entries are the planar ones, bit for bit.
- **Joints.** Each chain joint (foot–element 0, element i−1–element i, last element–head) is an
  ``ObjectJointSpherical`` at the joint point plus an ``ObjectConnectorRigidBodySpringDamper``
  with the rotational stiffness diag(k_t, k_o, k_b) and damping diag(d_t, d_o, d_b) in the joint
  frame (chord, in-plane normal, lateral) of the child element at rest. k_b, d_b are the planar
  chain's :attr:`~cbh_exu.beams.chain.ChainBeam.stiffness` and ``damping`` (rigid chain:
  E·w·t³/12/l; Hencky chain: its trapezoidal rule); the out-of-plane bending
  k_o = k_b·(t·w³)/(w·t³) (E·t·w³/12/l for the rigid chain) and the torsion k_t = k_b·G·J/(E·I)
  (G·J/l) follow the same rule, and so do their dampers (d_o/k_o = d_t/k_t = d_b/k_b, the beam's
  Kelvin–Voigt damping). The connector (Exudyn's default, non-intrinsic formulation) acts on the
  Tait-Bryan angles of the relative rotation: a rotation about the lateral axis alone gives
  exactly the planar spring k_b·β and damper d_b·β̇; out of the plane it is the usual small-angle
  rotational spring. Why these: the spherical joint is exact (an index-3 constraint, as the
  planar revolute joints) and the connector evaluates the three springs in C++ in one item. The
  intrinsic (rotation-vector) formulation gave the same energy balance at more CPU, and a
  kinematic tree would need three revolute links per joint and a dense minimal-coordinate mass
  matrix (a 3-D tree of this robot, 55 coordinates, costs more per Newton residual than these
  bodies; in the plane the tree is the slower formulation too): bench/RESULTS.md, section "The
  spatial robot (issue 20)". The rotor is an ``ObjectJointRevoluteZ`` about the head's lateral
  axis, offset by ``head.rotor_offset_y`` from the beam's mid-plane; its controller
  T = k_ctrl·(ω_des − ω_rel) an ``ObjectConnectorTorsionalSpringDamper`` (damping k_ctrl,
  velocity offset ω_des).
- **Contact.** The four corners of :mod:`cbh_exu.robots.spatial_contact` (Python reference or the
  symbolic connectors of :class:`cbh_exu.robots.contact_symbolic.SpatialSymbolicContact`);
  ``contact.points`` is the planar model's merging of corner pairs and is not used here.
- **Perturbations.** ``design.clamp_yaw`` turns the beam's clamp (and everything above it) about
  the foot's vertical; ``robot.initial_yaw`` and ``robot.initial_roll`` turn the whole robot at
  t = 0 (rolled, it rests on its lower long edge: lifted by W/2·|sin(roll)|).

Numerics: implicit generalized-α as for the planar robots (sparse LU, the constant mass matrix
reused), with ρ∞ <= 0.9 (:data:`cbh_exu.params.validation.SPATIAL_MAX_SPECTRAL_RADIUS`: with
its index-3 joints on Lie-group nodes it diverged from 0.95 on). Exudyn 1.13.6 stores a Lie-group
node's rotation vector through a matrix logarithm whose precision near the identity is ~1e-8 rad
(a body at its reference orientation that turns by less per step keeps none of it): the foot,
which starts at the identity, differs from the planar robot's pitch by that much at the start.

Coordinates ``q`` (Exudyn's ODE2 coordinates, displacements from :attr:`SpatialChainRobot.q_ref`):
6 per body, (X, Y, Z, rotation vector) with velocities (Ẋ, Ẏ, Ż, body-frame angular velocity):
foot [0:6] (reference 0, so ``q[0:2]`` are the foot's x and height as in the planar robots;
``q[2]`` is its lateral coordinate −y, not the pitch), element i [6+6i : 12+6i], the rotor last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
from scipy.spatial.transform import Rotation

from ..beams.chain import ChainBeam
from ..beams.layout import wrap
from ..beams.registry import chain_beam
from ..beams.stress import BeamStress, section_modulus
from .parts import rotor_properties
from .spatial_contact import SpatialFootContact, foot_corners

if TYPE_CHECKING:
    from ..params import HopperParams

#: coordinates of one Lie-group rigid-body node
NODE_COORDS = 6


#: [N·m/rad] the rotor's hold in a static solve: gravity's largest torque on the rotor is
#: m·g·c ≈ 0.013 N·m for Table 2.4, held to ~1e-8 rad
HOLD_STIFFNESS = 1e6


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about Exudyn's X (the forward axis) by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about Exudyn's Y (the vertical) by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about Exudyn's Z (the lateral axis, −y) by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def joint_stiffness(p: HopperParams, beam: ChainBeam) -> tuple[np.ndarray, np.ndarray]:
    """Rotational stiffness [N·m/rad] and damping [N·m·s/rad] (N, 3) of every chain joint about
    (torsion, out-of-plane bending, in-plane bending): the planar chain's k_b and d_b, and
    k_o = k_b·I_o/I, k_t = k_b·G·J/(E·I) with the same damping-to-stiffness ratio."""
    d = p.design
    factors = np.array([d.G * d.torsion_constant_J / (d.E * d.second_moment_I),
                        d.second_moment_out_of_plane / d.second_moment_I, 1.0])
    k = beam.stiffness[:, None] * factors[None, :]
    c = beam.damping[:, None] * factors[None, :]
    k[:, 2] = beam.stiffness  # the planar values themselves (no round-off from a factor 1.0)
    c[:, 2] = beam.damping
    return k, c


def rotor_inertia(p: HopperParams) -> tuple[float, float, float]:
    """Principal inertias [kg·m²] of rotor + link about their centre of mass: about the radial
    axis, the in-plane normal and the lateral (spin) axis. The report's point mass on a thin link
    has none about the radial axis; that rotation is the head's (the revolute joint constrains
    it), and a massless one made the Lie-group integrator diverge within 20 ms once the rotor was
    off the mid-plane. It is taken as J_rot, the inertia about the two other axes (for Table
    2.4: 2.8e-6 kg·m², 2e-4 of the robot's roll inertia 0.013 kg·m² about the foot)."""
    _, _, i_rot = rotor_properties(p)
    return i_rot, i_rot, i_rot


def _rotvec(a: np.ndarray, angle: float, planar: bool) -> list[float]:
    """Rotation vector of ``a``·R_Z(angle); exactly (0, 0, angle) when ``a`` is the identity."""
    if planar:
        return [0.0, 0.0, wrap(angle) if abs(angle) > math.pi else float(angle)]
    return [float(v) for v in Rotation.from_matrix(a @ rot_z(angle)).as_rotvec()]


class SpatialChainRobot(SpatialFootContact):
    """One chain hopper as 3-D rigid bodies (module doc); a :class:`~cbh_exu.robots.protocol.
    HopperModel` whose kinematics carry the planar keys plus the lateral signals."""

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None, *, static: bool = False):
        #: a static twin (:meth:`static_twin`), not the simulated robot
        self.static = bool(static)
        if self.static:  # upright, heading 0, the Python contact (placement: static_placement)
            p = p.replace(robot={"initial_roll": 0.0, "initial_yaw": 0.0},
                          contact={"backend": "python"})
        self.p = p
        self.beam = beam if beam is not None else chain_beam(p)
        self.points = foot_corners(p)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        n_seg = self.beam.n_segments
        self.i_beam = NODE_COORDS  # element i: q[6 + 6i : 12 + 6i]
        self.i_rotor = NODE_COORDS * (1 + n_seg)
        self.n = self.i_rotor + NODE_COORDS
        self._build()

    @classmethod
    def from_params(cls, p: HopperParams, *, static: bool = False) -> SpatialChainRobot:
        """The spatial robot of ``p`` with the chain of ``beam.kind`` (``static``: its static
        twin, :meth:`static_twin`)."""
        return cls(p, chain_beam(p), static=static)

    @classmethod
    def static_twin(cls, p: HopperParams) -> SpatialChainRobot:
        """The system a static start solves for the robot of ``p``
        (:func:`cbh_exu.simulation.start.static_equilibrium`; :meth:`static_placement` maps its
        solution onto the robot of ``p``): the same bodies, joints, springs and contact law, with
        three differences, all of parametrization, none of physics:

        - the chain elements and the rotor on Tait-Bryan nodes (``NodeRigidBodyRxyz``, angles
          x-y-z: no singularity for these attitudes, whose middle angle stays near 0) instead of
          Lie-group nodes: Exudyn's static solver adds its Newton increment to a Lie-group
          node's rotation vector while its Jacobian is that of a body-frame rotation increment,
          which agree only for small rotations or increments about the rotation's own axis (the
          symmetric robot); an element turned by up to π in the beam plane that also turns out
          of it (a rotor offset, a clamp yaw) made Newton diverge. The foot keeps its Lie-group
          node (it stands within milliradians of its reference, where the two agree) and with
          it the contact load, whose Jacobian is given exactly (:meth:`contact_jacobian`:
          Exudyn's numerical one misses the rotation columns on a Lie-group node);
        - upright and heading 0 (``robot.initial_roll``, ``initial_yaw`` are applied by the
          placement: the law has no preferred ground direction, and a rolled robot is released
          from the tilted equilibrium);
        - the Python contact (the symbolic connectors' Jacobian has the same blind spot; the
          law, and so the equilibrium, is the same).
        """
        return cls.from_params(p, static=True)

    # ----------------------------------------------------------------------------------------
    def _body(self, pos, rotvec, mass: float, inertia, *, q0=None, v0=(0.0,) * 6,
              foot: bool = False) -> tuple[int, int]:
        """A Lie-group rigid body with its centre of mass at its node, and its weight (a static
        twin's bodies but the ``foot``: on a Tait-Bryan node, :meth:`static_twin`)."""
        mbs = self.mbs
        if self.static and not foot:
            node = mbs.AddNode(eii.NodeRigidBodyRxyz(
                referenceCoordinates=[float(c) for c in (*pos, *self._reference_rotation(rotvec))],
                initialCoordinates=[0.0] * 6, initialVelocities=[0.0] * 6,
                visualization=eii.VNodeRigidBodyRxyz(show=False)))
        else:
            node = mbs.AddNode(eii.NodeRigidBodyRotVecLG(
                referenceCoordinates=[float(c) for c in (*pos, *rotvec)],
                initialCoordinates=[0.0] * 6 if q0 is None else [float(c) for c in q0],
                initialVelocities=[float(c) for c in v0],
                visualization=eii.VNodeRigidBodyRotVecLG(show=False)))
        body = mbs.AddObject(eii.ObjectRigidBody(
            nodeNumber=node, mass=float(mass),
            inertia=[float(inertia[0]), float(inertia[1]), float(inertia[2]), 0.0, 0.0, 0.0],
            visualization=eii.VObjectRigidBody(show=False)))
        m = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=m,
                                             loadVector=[0.0, -self.p.sim.gravity_g, 0.0]))
        return node, body

    def _reference_rotation(self, rotvec) -> list[float]:
        """The reference rotation coordinates of a chain element or the rotor whose rotation
        vector is ``rotvec``: the rotation vector itself on a Lie-group node, the Tait-Bryan
        angles x-y-z on a static twin's node (:meth:`static_twin`)."""
        if not self.static:
            return [float(c) for c in rotvec]
        return [float(c) for c in Rotation.from_rotvec(np.asarray(rotvec, float)).as_euler("XYZ")]

    def _marker(self, body: int, local, rotation: np.ndarray | None = None) -> int:
        local = [float(c) for c in local]
        if rotation is None:
            return self.mbs.AddMarker(eii.MarkerBodyRigid(
                bodyNumber=body, localPosition=local,
                visualization=eii.VMarkerBodyRigid(show=False)))
        return self.mbs.AddMarker(eii.MarkerBodyRigid(
            bodyNumber=body,
            localHT=exu.HT(rotation=np.asarray(rotation, float), translation=local),
            visualization=eii.VMarkerBodyRigid(show=False)))

    def _build(self) -> None:
        p, b, mbs = self.p, self.beam, self.mbs
        d, h, r = p.design, p.head, p.robot
        n_seg = b.n_segments
        roll, yaw, clamp = float(r.initial_roll), float(r.initial_yaw), float(d.clamp_yaw)
        self.attitude0 = rot_y(yaw) @ rot_x(roll)  # the whole robot at t = 0
        self.clamp_rotation = rot_y(clamp)  # the beam's clamp on the foot
        planar = roll == 0.0 and yaw == 0.0 and clamp == 0.0
        lift = 0.5 * p.foot.width_W * abs(math.sin(roll))  # rests on its lower long edge
        a0, ac = self.attitude0, self.clamp_rotation
        beam_frame = a0 @ ac  # beam plane (x, z of the planar robot) → world, at t = 0
        origin = np.array([0.0, lift, 0.0])

        def world(xz) -> np.ndarray:
            return origin + beam_frame @ np.array([float(xz[0]), float(xz[1]), 0.0])

        foot_rv = [0.0, 0.0, 0.0] if planar else [float(v) for v in
                                                 Rotation.from_matrix(a0).as_rotvec()]
        self.foot_node, self.foot = self._body(
            [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], p.foot.mass_M, p.foot.inertia_tensor,
            q0=[0.0, lift, 0.0, *foot_rv], foot=True)

        self.theta_ref = np.cumsum(b.rest_angles)  # rest absolute angles in the beam plane
        k_rot, d_rot = joint_stiffness(p, b)
        self.k_rot = k_rot
        w2t2 = d.width**2 + d.thickness**2
        q_ref = [0.0] * 6
        self.seg_nodes, self.seg_bodies, self.joints, self.springs = [], [], [], []
        start = np.zeros(2)
        prev_body, prev_marker_at, prev_rot = self.foot, (0.0, 0.0, 0.0), ac @ rot_z(
            float(b.rest_angles[0]))
        for i in range(n_seg):
            li, th = float(b.lengths[i]), float(self.theta_ref[i])
            e = np.array([math.cos(th), math.sin(th)])
            com = start + 0.5 * li * e
            m, i_bend = float(b.masses[i]), float(b.inertias[i])
            i_axial = m * w2t2 / 12.0  # the strip's (the report's 0, see module doc)
            if i == n_seg - 1:  # the head: M_top on the top element (Table 2.4)
                m = m + h.mass_top_M
                i_bend = i_bend + h.mass_top_M * li**2 / 12.0
            pos = world(com)
            rv = _rotvec(beam_frame, th, planar)
            node, body = self._body(pos, rv, m, (i_axial, i_bend, i_bend))
            q_ref += [*pos, *self._reference_rotation(rv)]
            m_parent = self._marker(prev_body, prev_marker_at, prev_rot)
            m_child = self._marker(body, (-0.5 * li, 0.0, 0.0))
            self.joints.append(mbs.AddObject(eii.ObjectJointSpherical(
                markerNumbers=[m_parent, m_child],
                visualization=eii.VObjectJointSpherical(show=False))))
            stiff = np.zeros((6, 6))
            damp = np.zeros((6, 6))
            stiff[3:, 3:] = np.diag(k_rot[i])
            damp[3:, 3:] = np.diag(d_rot[i])
            self.springs.append(mbs.AddObject(eii.ObjectConnectorRigidBodySpringDamper(
                markerNumbers=[m_parent, m_child], stiffness=stiff, damping=damp,
                offset=[0.0] * 6, useIntrinsicFormulation=False,
                visualization=eii.VObjectConnectorRigidBodySpringDamper(show=False))))
            self.seg_nodes.append(node)
            self.seg_bodies.append(body)
            if i + 1 < n_seg:
                prev_body, prev_marker_at = body, (0.5 * li, 0.0, 0.0)
                prev_rot = rot_z(float(b.rest_angles[i + 1]))
            start = start + li * e
        self.head_node, self.head = self.seg_nodes[-1], self.seg_bodies[-1]

        # the rotor: its plane offset laterally by rotor_offset_y (+y, i.e. Exudyn -Z)
        m_rot, c_rot, _ = rotor_properties(p)
        th_h = float(self.theta_ref[-1])
        head_c = np.array(q_ref[-6:-3])
        off_local = np.array([0.0, 0.0, -float(h.rotor_offset_y)])
        ang = th_h + h.initial_angle
        e_r = beam_frame @ np.array([math.cos(ang), math.sin(ang), 0.0])
        axis = beam_frame @ np.array([0.0, 0.0, 1.0])
        rc = head_c + beam_frame @ rot_z(th_h) @ off_local + c_rot * e_r
        w0 = h.direction * h.initial_speed
        v_c = w0 * np.cross(axis, c_rot * e_r)
        rv = _rotvec(beam_frame, ang, planar)
        self.rotor_node, self.rotor = self._body(
            rc, rv, m_rot, rotor_inertia(p), v0=(*v_c, 0.0, 0.0, w0))
        q_ref += [*rc, *self._reference_rotation(rv)]
        m_head = self._marker(self.head, off_local)
        m_rotor = self._marker(self.rotor, (-c_rot, 0.0, 0.0))
        self.rotor_joint = mbs.AddObject(eii.ObjectJointRevoluteZ(
            markerNumbers=[m_head, m_rotor], visualization=eii.VObjectJointRevoluteZ(show=False)))
        self.motor = mbs.AddObject(eii.ObjectConnectorTorsionalSpringDamper(
            markerNumbers=[m_head, m_rotor], stiffness=0.0, damping=h.gain_k_ctrl,
            velocityOffset=h.direction * d.omega,
            visualization=eii.VObjectConnectorTorsionalSpringDamper(show=False)))
        self.q_ref = np.asarray(q_ref, dtype=float)
        assert len(self.q_ref) == self.n
        # the rest rotations of the joint frames relative to their parents (energy, stress)
        self._joint_rest = np.stack([ac @ rot_z(float(b.rest_angles[0]))]
                                    + [rot_z(float(a)) for a in b.rest_angles[1:]])
        self._init_contact()
        if self.static:
            self.mbs.SetObjectParameter(self.contact_object, "jacobianUserFunction",
                                        self.contact_jacobian)

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (signed; ``head.direction`` gives the sense)."""
        self.mbs.SetObjectParameter(self.motor, "velocityOffset",
                                    self.p.head.direction * float(omega))

    def hold_rotor(self) -> int:
        """Hold the rotor at its angle relative to the head for a static solve with the rotor at
        rest (:func:`cbh_exu.simulation.start.static_equilibrium`): the motor's torsional
        spring-damper made stiff (:data:`HOLD_STIFFNESS`, ω_des = 0, its rest angle
        ``head.initial_angle``), so the relative rotation stays within m·g·c/K of its initial
        value (an exact constraint would duplicate the
        revolute joint's five); returns the connector."""
        self.mbs.SetObjectParameter(self.motor, "stiffness", HOLD_STIFFNESS)
        self.mbs.SetObjectParameter(self.motor, "velocityOffset", 0.0)
        # the connector measures the rotor's angle relative to the head (wrapped), which is
        # head.initial_angle as built: held there
        self.mbs.SetObjectParameter(self.motor, "offset", float(wrap(self.p.head.initial_angle)))
        return self.motor

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:
        """Sparse LU and the constant mass matrix reused (every body is a Lie-group rigid body
        with its centre of mass at its node)."""
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        ss.timeIntegration.reuseConstantMassMatrix = True

    def total_mass(self) -> float:
        """Mass of the whole robot [kg] (the planar robot's)."""
        m_rot, _, _ = rotor_properties(self.p)
        return float(self.p.foot.mass_M + self.beam.masses.sum() + self.p.head.mass_top_M + m_rot)

    # -- state → parts ----------------------------------------------------------------------
    def _bodies(self, q: np.ndarray, qt: np.ndarray):
        """Positions (T, B, 3), rotation matrices (T, B, 3, 3), velocities (T, B, 3) and body-frame
        angular velocities (T, B, 3) of every body (foot, elements, rotor)."""
        q = np.atleast_2d(q)
        qt = np.atleast_2d(qt)
        x = (q + self.q_ref[None, :]).reshape(q.shape[0], -1, NODE_COORDS)
        v = qt.reshape(qt.shape[0], -1, NODE_COORDS)
        rot = Rotation.from_rotvec(x[..., 3:].reshape(-1, 3)).as_matrix().reshape(
            x.shape[0], x.shape[1], 3, 3)
        if self.static:  # a static twin: Tait-Bryan angles but for the foot (rates not used)
            rot[:, 1:] = Rotation.from_euler("XYZ", x[:, 1:, 3:].reshape(-1, 3)).as_matrix(
            ).reshape(x.shape[0], x.shape[1] - 1, 3, 3)
        return x[..., :3], rot, v[..., :3], v[..., 3:]

    def static_placement(self, q: np.ndarray, states: list, target: SpatialChainRobot
                         ) -> tuple[np.ndarray, list]:
        """The static twin's solution ``q`` (this robot's coordinates, :meth:`static_twin`) and
        its contact ``states`` as the coordinates and states of ``target``, the robot of the
        parameters this twin was built for (its Lie-group rotation vectors; velocities zero).

        The pose of every body is turned about the foot's middle by the target's attitude
        R_y(initial_yaw)·R_x(initial_roll) and lifted by W/2·|sin(initial_roll)| (as the
        stress-free start turns its shape: a rolled robot rests on its lower long edge). Turned
        by a yaw alone it is the equilibrium, its stick anchors turned with it; rolled, it is
        the equilibrium tilted onto its edge and released at rest (not an equilibrium: the
        perturbation), the corners below the ground in stick anchored where they are, the
        others airborne."""
        if not self.static:
            raise ValueError("static_placement maps a static twin's solution (static_twin)")
        pos, rot, _, _ = self._bodies(q, np.zeros_like(q))
        pos, rot = pos[0], rot[0]
        r = target.p.robot
        roll, yaw = float(r.initial_roll), float(r.initial_yaw)
        att = rot_y(yaw) @ rot_x(roll)
        pivot = pos[0].copy()
        pos = pivot + (pos - pivot) @ att.T + np.array([0.0, 0.5 * target.p.foot.width_W
                                                        * abs(math.sin(roll)), 0.0])
        rot = np.einsum("ij,bjk->bik", att, rot)
        ref = target.q_ref.reshape(-1, NODE_COORDS)
        rv = Rotation.from_matrix(rot).as_rotvec()
        # the rotation vector of each rotation nearest the target's reference (θ ± 2π along it)
        angle = np.linalg.norm(rv, axis=1)
        axis = np.divide(rv, angle[:, None], out=np.zeros_like(rv), where=angle[:, None] > 0)
        cands = rv[:, None, :] + 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])[None, :, None] \
            * axis[:, None, :]
        best = np.argmin(np.linalg.norm(cands - ref[:, None, 3:], axis=2), axis=1)
        rv = cands[np.arange(len(rv)), best]
        out = np.concatenate([pos - ref[:, :3], rv - ref[:, 3:]], axis=1).ravel()
        if roll != 0.0:
            law = self.contact_law
            kin = target.points_kinematics(out, np.zeros_like(out))
            states = [law.stick_state(*k) if law.height(*k) < 0.0
                      else replace(law.stick_state(*k), stance=False) for _, *k in kin]
        elif yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            px, py = float(pivot[0]), -float(pivot[2])  # the report's x, y of the foot's middle
            states = [replace(st, anchor_x=px + c * (st.anchor_x - px) - s * (st.anchor_y - py),
                              anchor_y=py + s * (st.anchor_x - px) + c * (st.anchor_y - py))
                      for st in states]
        return out, list(states)

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """The keys of :meth:`cbh_exu.robots.chain_tree.Robot.kinematics` for samples (T, n), in
        the report's x (forward) and z (up), plus the lateral signals.

        Planar keys: ``foot``/``foot_v`` (x, z, pitch and their rates; pitch = the foot's angle
        about its lateral axis, its rate the angular velocity about that axis), ``nodes`` (T, N+1,
        2) joint points, ``angles``/``omegas`` (T, N) element angles in the beam's vertical plane
        (from the foot's heading) and their rates about the beam's lateral axis, ``com``/``com_v``,
        ``head``/``head_v``, ``rotor``, ``rotor_com``/``rotor_com_v``, ``rotor_rel_angle``/
        ``rotor_rel_omega`` (unwrapped along the samples: consecutive samples must be less than
        half a rotor turn apart), ``rotor_abs_angle``/``rotor_abs_omega``, ``n_segments``.
        Lateral keys: ``foot_y`` [m] (lateral position of the foot's middle, + left), ``foot_yaw``
        [rad] (heading, + counter-clockwise from above, unwrapped along the samples),
        ``foot_roll`` [rad] (+ left side up), and 3-D positions (x, y, z) ``foot_3d``,
        ``nodes_3d``, ``head_3d``, ``rotor_3d`` and ``com_3d`` (the whole robot's centre of
        mass).
        """
        pos, rot, vel, om = self._bodies(q, qt)
        b = self.beam
        n_seg = b.n_segments
        T = pos.shape[0]
        rf = rot[:, 0]
        yaw = np.unwrap(np.arctan2(-rf[:, 2, 0], rf[:, 0, 0]), axis=0)
        pitch = np.arctan2(rf[:, 1, 0], np.hypot(rf[:, 1, 1], rf[:, 1, 2]))
        roll = np.arctan2(-rf[:, 1, 2], rf[:, 1, 1])
        om_glob = np.einsum("tbij,tbj->tbi", rot, om)
        lat_f = rf[:, :, 2]
        # the beam's vertical plane: the foot's heading turned by the clamp's yaw
        psi = yaw + float(self.p.design.clamp_yaw)
        fwd = np.stack([np.cos(psi), np.zeros(T), -np.sin(psi)], axis=-1)
        lat = np.stack([np.sin(psi), np.zeros(T), np.cos(psi)], axis=-1)
        seg_pos, seg_rot = pos[:, 1:1 + n_seg], rot[:, 1:1 + n_seg]
        chord = seg_rot[..., :, 0]  # (T, N, 3) chord directions
        raw = np.arctan2(chord[..., 1], np.einsum("tnk,tk->tn", chord, fwd))
        rest = self.theta_ref[None, :]
        ang = rest + (raw - rest + np.pi) % (2.0 * np.pi) - np.pi
        omegas = np.einsum("tnk,tk->tn", om_glob[:, 1:1 + n_seg], lat)
        half = 0.5 * b.lengths[None, :, None] * chord
        nodes3 = np.concatenate([seg_pos - half, seg_pos[:, -1:] + half[:, -1:]], axis=1)
        # the rotor relative to the head (about the head's lateral axis)
        r_h, r_r = rot[:, n_seg], rot[:, n_seg + 1]
        rel = np.einsum("tji,tjk->tik", r_h, r_r)
        h = self.p.head
        rel_ang = np.unwrap(np.arctan2(rel[:, 1, 0], rel[:, 0, 0]) - h.initial_angle, axis=0)
        rel_ang = (rel_ang + np.pi) % (2.0 * np.pi) - np.pi if T == 1 else \
            rel_ang - 2.0 * np.pi * np.round(rel_ang[0] / (2.0 * np.pi))
        rel_om = np.einsum("tij,tj->ti", rel, om[:, n_seg + 1])[:, 2] - om[:, n_seg, 2]
        r_abs_om = np.einsum("tk,tk->t", om_glob[:, n_seg + 1], lat)
        head3, rotor3 = pos[:, n_seg], pos[:, n_seg + 1]
        _, c_rot, _ = rotor_properties(self.p)
        e_r = rot[:, n_seg + 1, :, 0]
        rotor_mass = rotor3 + (h.rotor_radius_r - c_rot) * e_r

        def xz(a: np.ndarray) -> np.ndarray:
            return a[..., [0, 1]]

        def xyz(a: np.ndarray) -> np.ndarray:
            return np.stack([a[..., 0], -a[..., 2], a[..., 1]], axis=-1)

        return {
            "foot": np.stack([pos[:, 0, 0], pos[:, 0, 1], pitch], axis=-1),
            "foot_v": np.stack([vel[:, 0, 0], vel[:, 0, 1],
                                np.einsum("tk,tk->t", om_glob[:, 0], lat_f)], axis=-1),
            "rotor_rel_angle": rel_ang, "rotor_rel_omega": rel_om,
            "nodes": xz(nodes3), "angles": ang, "omegas": omegas,
            "com": xz(seg_pos), "com_v": xz(vel[:, 1:1 + n_seg]),
            "head": xz(head3), "head_v": xz(vel[:, n_seg]),
            "rotor": xz(rotor_mass), "rotor_com": xz(rotor3), "rotor_com_v": xz(vel[:, n_seg + 1]),
            "rotor_abs_angle": ang[:, -1] + h.initial_angle + rel_ang,
            "rotor_abs_omega": r_abs_om, "n_segments": np.array(n_seg),
            "foot_y": -pos[:, 0, 2], "foot_yaw": yaw, "foot_roll": roll,
            "foot_3d": xyz(pos[:, 0]), "nodes_3d": xyz(nodes3), "head_3d": xyz(head3),
            "rotor_3d": xyz(rotor_mass),
            "com_3d": xyz(np.einsum("b,tbk->tk", self.body_masses(), pos)
                          / float(self.body_masses().sum())),
        }

    def joint_rotations(self, q: np.ndarray) -> np.ndarray:
        """Angles (T, N, 3) [rad] of every chain joint's relative rotation in its joint frame,
        about (chord: torsion, in-plane normal: out-of-plane bending, lateral: in-plane bending):
        the Tait-Bryan angles R = R_x(a)·R_y(b)·R_z(c) the connectors' springs act on (for a
        rotation about the lateral axis alone, the planar joint deviation)."""
        _, rot, _, _ = self._bodies(q, np.zeros_like(np.atleast_2d(q)))
        n_seg = self.beam.n_segments
        parent = rot[:, :n_seg] @ self._joint_rest[None]  # the parents' joint frames
        rel = np.einsum("tnji,tnjk->tnik", parent, rot[:, 1:1 + n_seg])
        a = np.arctan2(-rel[..., 1, 2], rel[..., 2, 2])
        b = np.arctan2(rel[..., 0, 2], np.hypot(rel[..., 1, 2], rel[..., 2, 2]))
        c = np.arctan2(-rel[..., 0, 1], rel[..., 0, 0])
        return np.stack([a, b, c], axis=-1)

    def body_masses(self) -> np.ndarray:
        """Mass [kg] of every body in coordinate order: foot, chain elements (the head's with
        M_top), rotor with its link."""
        p, b = self.p, self.beam
        m_rot, _, _ = rotor_properties(p)
        masses = np.concatenate([[p.foot.mass_M], b.masses, [m_rot]])
        masses[-2] += p.head.mass_top_M
        return masses

    def energy(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Kinetic, gravitational and elastic energy [J] of samples q, qt (T, n); the elastic
        energy is ½·θᵀ·K·θ of every joint's angles θ (:meth:`joint_rotations`)."""
        p, b = self.p, self.beam
        pos, _, vel, om = self._bodies(q, qt)
        masses = self.body_masses()
        inertia = np.zeros((len(masses), 3))
        inertia[0] = p.foot.inertia_tensor
        w2t2 = p.design.width**2 + p.design.thickness**2
        inertia[1:-1, 0] = b.masses * w2t2 / 12.0
        inertia[1:-1, 1] = b.inertias
        inertia[1:-1, 2] = b.inertias
        inertia[-2, 1:] += p.head.mass_top_M * b.lengths[-1] ** 2 / 12.0
        inertia[-1] = rotor_inertia(p)
        ke = 0.5 * np.sum(masses * np.sum(vel**2, axis=-1), axis=1)
        ke += 0.5 * np.sum(inertia[None] * om**2, axis=(1, 2))
        pe = p.sim.gravity_g * np.sum(masses * pos[..., 1], axis=1)
        nu = self.joint_rotations(q)
        el = 0.5 * np.sum(self.k_rot[None] * nu**2, axis=(1, 2))
        return {"kinetic": ke, "potential": pe, "elastic": el, "total": ke + pe + el}

    def bending_stress(self, q: np.ndarray, kin: dict[str, np.ndarray] | None = None
                       ) -> BeamStress:
        """σ [Pa] at the elastic joints: the in-plane and out-of-plane bending moments of the
        joint springs at the section's corner fibre, k_b·|ν_b|/W_b + k_o·|ν_o|/W_o
        (W_b = w·t²/6, W_o = t·w²/6; the planar chain's σ when ν_o = 0; torsion's shear is left
        out). ``kin`` is not needed (the joint rotations come from ``q``)."""
        d, chain = self.p.design, self.beam
        nu = self.joint_rotations(q)
        sigma = (np.abs(nu[..., 2]) * self.k_rot[None, :, 2] / section_modulus(d.width, d.thickness)
                 + np.abs(nu[..., 1]) * self.k_rot[None, :, 1]
                 / section_modulus(d.thickness, d.width))
        elastic = chain.lengths[:-1]
        pos = np.concatenate([[0.0], np.cumsum(elastic)]) / float(np.sum(elastic))
        return BeamStress(sigma, pos)

    def foot_outputs(self, q: np.ndarray, qt: np.ndarray) -> dict[str, float]:
        """The foot's signals of one state from :meth:`kinematics` (``q[2]`` is the lateral
        coordinate here, not the pitch): ``foot_x``, ``foot_z`` [m], ``foot_pitch`` [rad],
        ``forward_speed`` [m/s] (the foot's ẋ), ``foot_y`` [m], ``foot_yaw``, ``foot_roll``
        [rad]."""
        kin = self.kinematics(q, qt)
        f = kin["foot"][0]
        return {"foot_x": float(f[0]), "foot_z": float(f[1]), "foot_pitch": float(f[2]),
                "forward_speed": float(qt[0]), "foot_y": float(kin["foot_y"][0]),
                "foot_yaw": float(kin["foot_yaw"][0]), "foot_roll": float(kin["foot_roll"][0])}

    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """Head centre x, z [m], rotor angle [rad] (wrapped to [−π, π): one sample) and speed
        [rad/s] relative to the head."""
        kin = self.kinematics(q, qt)
        return (float(kin["head"][0, 0]), float(kin["head"][0, 1]),
                float(kin["rotor_rel_angle"][0]), float(kin["rotor_rel_omega"][0]))

    # -- the clamped structure (statics) -----------------------------------------------------
    @classmethod
    def clamped_model(cls, p: HopperParams, *, head: bool = True) -> SpatialChainRobot:
        """The robot of ``p`` for static analyses (call :meth:`clamp`); without ``head`` the head
        segment's chord mass is off as well (the bare beam; M_top and the rotor: ``p``'s)."""
        beam = chain_beam(p)
        if not head:
            masses, inertias = beam.masses.copy(), beam.inertias.copy()
            masses[-1], inertias[-1] = 0.0, 0.0
            beam = replace(beam, masses=masses, inertias=inertias)
        return cls(p, beam)

    def clamp(self, ground: int | None = None) -> None:
        """Fix the foot (all six coordinates) to a ground body and lock the rotor's angle about
        the head's lateral axis (``ground``, the planar robots' ground coordinate marker, is not
        needed)."""
        mbs = self.mbs
        g = mbs.AddObject(eii.ObjectGround(visualization=eii.VObjectGround(show=False)))
        m_ground = self._marker(g, (0.0, 0.0, 0.0), self.attitude0)
        m_foot = self._marker(self.foot, (0.0, 0.0, 0.0))
        mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m_ground, m_foot],
                                             constrainedAxes=[1, 1, 1, 1, 1, 1],
                                             visualization=eii.VObjectJointGeneric(show=False)))
        _, c_rot, _ = rotor_properties(self.p)
        h = self.p.head
        m_head = self._marker(self.head, (0.0, 0.0, -float(h.rotor_offset_y)),
                              rot_z(float(h.initial_angle)))
        m_rotor = self._marker(self.rotor, (-c_rot, 0.0, 0.0))
        mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m_head, m_rotor],
                                             constrainedAxes=[0, 0, 0, 0, 0, 1],
                                             visualization=eii.VObjectJointGeneric(show=False)))
        mbs.SetObjectParameter(self.motor, "activeConnector", False)

    @property
    def beam_end_node(self) -> int:
        """Index in :meth:`kinematics`' ``nodes`` of the elastic beam's end (the head base)."""
        return self.beam.beam_end_segment + 1

    def load_marker(self, at: str) -> int:
        """A rigid marker (forces and torques) at the beam's end (``at="beam_end"``: the far end
        of the last elastic element) or the head centre (else)."""
        b = self.beam
        seg = b.beam_end_segment if at == "beam_end" else b.n_segments - 1
        local = 0.5 * float(b.lengths[seg]) if at == "beam_end" else 0.0
        return self._marker(self.seg_bodies[seg], (local, 0.0, 0.0))


@dataclass
class SpatialStatic:
    """A static solution of the clamped spatial structure (report's axes x, y, z)."""

    ok: bool
    displacement: np.ndarray  # (3,) [m] of the load point
    rotation: np.ndarray  # (3,) [rad] rotation vector of the load point's body, world frame
    q: np.ndarray  # static coordinates


def static_response_3d(p: HopperParams, force=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0), *,
                       at: str = "beam_end", gravity: bool = False, load_steps: int = 1
                       ) -> SpatialStatic:
    """Static deflection of the spatial robot's beam, foot clamped and rotor locked, under a
    ``force`` [N] and a ``torque`` [N·m] (report's axes: x forward, y left, z up) at the beam's
    end or the head centre (``at``), with or without gravity; the contact law is off (the foot
    is clamped). Exudyn's static solver with ``load_steps`` load steps."""
    q = p.replace(contact={"k_z": 0.0, "d_z": 0.0, "k_xy": 0.0, "d_xy": 0.0},
                  sim={"gravity_g": p.sim.gravity_g if gravity else 0.0})
    robot = SpatialChainRobot.clamped_model(q)
    robot.clamp()
    mbs = robot.mbs
    m = robot.load_marker(at)
    fx, fy, fz = (float(c) for c in force)
    tx, ty, tz = (float(c) for c in torque)
    mbs.AddLoad(eii.LoadForceVector(markerNumber=m, loadVector=[fx, fz, -fy]))
    mbs.AddLoad(eii.LoadTorqueVector(markerNumber=m, loadVector=[tx, tz, -ty]))
    mbs.Assemble()
    q0 = np.array(mbs.systemData.GetODE2Coordinates())
    scale = max(float(np.hypot(np.hypot(fx, fy), fz)), float(np.hypot(np.hypot(tx, ty), tz)),
                robot.total_mass() * q.sim.gravity_g)
    ss = exu.SimulationSettings()
    st = ss.staticSolver
    st.numberOfLoadSteps = int(load_steps)
    # converged tightly: the residual's rotational rows are torques on the stiff out-of-plane
    # springs, and the planar structure's tolerance (1e-4 of the load) left visible errors in the
    # head's sag here
    st.newton.relativeTolerance = 1e-12
    st.newton.absoluteTolerance = 1e-10 * scale
    st.newton.maxIterations = 100
    st.verboseMode = 0
    st.adaptiveStep = True
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    try:
        ok = bool(mbs.SolveStatic(ss))
    except Exception:  # noqa: BLE001 -- a failed static solve is reported, not raised
        ok = False
    qs = np.array(mbs.systemData.GetODE2Coordinates())
    b = robot.beam
    seg = b.beam_end_segment if at == "beam_end" else b.n_segments - 1

    def point(qq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, rot, _, _ = robot._bodies(qq, np.zeros_like(qq))
        local = np.array([0.5 * float(b.lengths[seg]) if at == "beam_end" else 0.0, 0.0, 0.0])
        x = pos[0, 1 + seg] + rot[0, 1 + seg] @ local
        return np.array([x[0], -x[2], x[1]]), rot[0, 1 + seg]

    x0, r0 = point(q0)
    x1, r1 = point(qs)
    rv = Rotation.from_matrix(r1 @ r0.T).as_rotvec()
    return SpatialStatic(ok, x1 - x0, np.array([rv[0], -rv[2], rv[1]]), qs)
