"""The hopper with a flexible ANCF beam: foot, ANCF cable, head and rotor as Exudyn bodies.

Same physics and interface as :class:`cbh_exu.robots.chain_tree.Robot` (the chain models),
different beam:

- **foot**: ``ObjectRigidBody2D`` (mass M_foot, inertia M_foot·L_foot²/12), node at the foot's
  middle (the beam's clamp), reference (0, 0, 0);
- **beam**: N ``ObjectANCFCable2D`` elements, :mod:`cbh_exu.beams.ancf` (curved stress-free
  reference, equal arc length, gravity as mass-proportional loads);
- **clamps**: ``ObjectJointGeneric`` (x, y and rotation about z constrained) between
  ``MarkerBodyRigid`` on the foot (joint frame rotated to the beam's start tangent, offset angle
  included) and on the first element at ξ = 0; likewise between the last element's end and the
  head;
- **head**: the rigid head fixed by the design (:mod:`cbh_exu.beams.layout`, the same for every
  beam model): an ``ObjectRigidBody2D`` on the last of the 16 equal chords of the centre curve
  (centre at the chord's middle, angle along it), mass M_top + the chord's beam mass, inertia
  (that mass)·l_h²/12; the beam (foot to head base) is clamped to its base at the curve's
  tangent angle there;
- **rotor**: ``ObjectRigidBody2D`` (rotor + link, node at its centre of mass) on a
  ``RevoluteJoint2D`` at the head's centre; the P speed controller T = k_ctrl·(ω_des − ω_rel)
  is an ``ObjectConnectorCoordinateSpringDamperExt`` on the two rotation coordinates with
  damping k_ctrl and velocity offset ω_des (C++; ω_rel relative to the head);
- **contact**: :class:`cbh_exu.robots.foot.FootContact`, as for the chain models: the report's law
  (:mod:`cbh_exu.contact`) inlined in the force user function of an ``ObjectGenericODE2`` on the
  foot node (one Python call per evaluation, from the foot's x, z, pitch), or with
  ``contact.backend = symbolic`` C++-evaluated connectors on foot-body markers
  (:mod:`cbh_exu.robots.contact_symbolic`).

Coordinates ``q`` as Exudyn stores them (displacements from the reference), in this order: foot
(x, z, φ) [0:3]; beam node j (x, z, x', z') [3+4j : 7+4j]; head (x, z, φ); rotor (x, z, φ).
Positions are reference + q (:attr:`q_ref`). Initial state: undeformed, at rest, foot on the
ground, rotor at ``head.initial_speed``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from ..beams.ancf import AncfBeam, add_ancf_beam, ancf_geometry, hermite_points, section
from ..beams.layout import design_layout, head_mass, robot_mass
from ..beams.stress import BeamStress, ancf_stress
from .foot import FootContact, foot_contact_points
from .parts import rotor_properties

if TYPE_CHECKING:
    from ..params import HopperParams


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class AncfRobot(FootContact):
    """One hopper with an ANCF beam; the interface of :class:`cbh_exu.robots.chain_tree.Robot`."""

    @classmethod
    def from_params(cls, p: HopperParams) -> AncfRobot:
        """The robot of ``p`` (with its head)."""
        return cls(p)

    def __init__(self, p: HopperParams, *, with_head: bool = True):
        self.p = p
        self.with_head = with_head
        self.points = foot_contact_points(p)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.geometry = ancf_geometry(p)
        self.layout = design_layout(p)
        self.section = section(p)
        self.n_elements = self.geometry.n_elements
        self.head_length = self.layout.head_length
        self.head_mass, self.head_inertia = head_mass(p, self.layout)
        self.i_beam = 3
        self.i_head = 3 + 4 * (self.n_elements + 1)
        self.i_rotor = self.i_head + 3
        self.n = self.i_rotor + 3 if with_head else self.i_head
        self._build()

    # ----------------------------------------------------------------------------------------
    def _build(self) -> None:
        p, mbs, geom = self.p, self.mbs, self.geometry
        g = p.sim.gravity_g
        grav = [0.0, -g, 0.0]
        q_ref = [0.0, 0.0, 0.0]
        self.foot_node = mbs.AddNode(eii.NodeRigidBody2D(
            referenceCoordinates=[0.0, 0.0, 0.0], visualization=eii.VNodeRigidBody2D(show=False)))
        self.foot = mbs.AddObject(eii.ObjectRigidBody2D(
            nodeNumber=self.foot_node, mass=p.foot.mass_M, inertia=p.foot.pitch_inertia,
            visualization=eii.VObjectRigidBody2D(show=False)))
        self._weight(self.foot, grav)

        self.beam: AncfBeam = add_ancf_beam(mbs, geom, self.section, gravity=g)
        for pos, sl in zip(geom.positions, geom.slopes, strict=True):
            q_ref += [pos[0], pos[1], sl[0], sl[1]]

        # joint frame on the foot: rotated to the beam's start tangent (offset angle included)
        m_foot = mbs.AddMarker(eii.MarkerBodyRigid(
            bodyNumber=self.foot, localHT=exu.HT(rotation=_rot(geom.start_angle),
                                                 translation=[0.0, 0.0, 0.0])))
        m_b0 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=self.beam.objects[0],
                                                 localPosition=[0.0, 0.0, 0.0]))
        self.clamp_foot = mbs.AddObject(eii.ObjectJointGeneric(
            markerNumbers=[m_foot, m_b0], constrainedAxes=[1, 1, 0, 0, 0, 1],
            visualization=eii.VObjectJointGeneric(show=False)))

        if self.with_head:
            h, lay = p.head, self.layout
            lh = self.head_length
            th = lay.head_angle
            centre = lay.head_centre
            self.head_node = mbs.AddNode(eii.NodeRigidBody2D(
                referenceCoordinates=[centre[0], centre[1], th],
                visualization=eii.VNodeRigidBody2D(show=False)))
            self.head = mbs.AddObject(eii.ObjectRigidBody2D(
                nodeNumber=self.head_node, mass=self.head_mass, inertia=self.head_inertia,
                visualization=eii.VObjectRigidBody2D(show=False)))
            self._weight(self.head, grav)
            q_ref += [centre[0], centre[1], th]
            m_bend = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=self.beam.objects[-1],
                                                       localPosition=[geom.element_length, 0, 0]))
            # the clamp's frame on the head: at its base, along the beam's end tangent
            m_head = mbs.AddMarker(eii.MarkerBodyRigid(
                bodyNumber=self.head, localHT=exu.HT(
                    rotation=_rot(geom.end_angle - th), translation=[-0.5 * lh, 0.0, 0.0])))
            self.clamp_head = mbs.AddObject(eii.ObjectJointGeneric(
                markerNumbers=[m_head, m_bend], constrainedAxes=[1, 1, 0, 0, 0, 1],
                visualization=eii.VObjectJointGeneric(show=False)))

            m_rot, c_rot, i_rot = rotor_properties(p)
            self.c_rot = c_rot
            ang = th + h.initial_angle
            er = np.array([math.cos(ang), math.sin(ang)])
            rc = centre + c_rot * er
            w0 = h.direction * h.initial_speed
            self.rotor_node = mbs.AddNode(eii.NodeRigidBody2D(
                referenceCoordinates=[rc[0], rc[1], ang],
                initialVelocities=[-w0 * c_rot * er[1], w0 * c_rot * er[0], w0],
                visualization=eii.VNodeRigidBody2D(show=False)))
            self.rotor = mbs.AddObject(eii.ObjectRigidBody2D(
                nodeNumber=self.rotor_node, mass=m_rot, inertia=i_rot,
                visualization=eii.VObjectRigidBody2D(show=False)))
            self._weight(self.rotor, grav)
            q_ref += [rc[0], rc[1], ang]
            m_hc = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=self.head,
                                                        localPosition=[0.0, 0.0, 0.0]))
            m_ra = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=self.rotor,
                                                        localPosition=[-c_rot, 0.0, 0.0]))
            self.rotor_joint = mbs.AddObject(eii.ObjectJointRevolute2D(
                markerNumbers=[m_hc, m_ra], visualization=eii.VObjectJointRevolute2D(show=False)))
            m_hphi = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.head_node,
                                                            coordinate=2))
            m_rphi = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.rotor_node,
                                                            coordinate=2))
            self.motor = mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamperExt(
                markerNumbers=[m_hphi, m_rphi], stiffness=0.0, damping=h.gain_k_ctrl,
                velocityOffset=h.direction * p.design.omega,
                visualization=eii.VObjectConnectorCoordinateSpringDamperExt(show=False)))

        self.q_ref = np.asarray(q_ref, dtype=float)
        assert len(self.q_ref) == self.n
        self._init_contact(3)

    # -- the clamped structure (:func:`cbh_exu.analysis.structure.clamped`)
    # ----------------------------
    @classmethod
    def clamped_model(cls, p: HopperParams, *, head: bool = True) -> AncfRobot:
        """The robot of ``p`` for the structure analyses, with or without head and rotor."""
        return cls(p, with_head=head)

    def clamp(self, ground: int) -> None:
        """Fix the foot's x, z, pitch to the ground coordinate marker ``ground`` and (with the
        head) lock the rotor's angle to the head's."""
        mbs = self.mbs
        for c in range(3):
            m = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.foot_node, coordinate=c))
            mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[ground, m]))
        if self.with_head:
            m0 = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.head_node, coordinate=2))
            m1 = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.rotor_node, coordinate=2))
            mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[m0, m1]))

    @property
    def beam_end_node(self) -> int:
        """Index in :meth:`kinematics`' ``nodes`` of the beam's end (its last node)."""
        return self.n_elements

    def load_marker(self, at: str) -> int:
        """A position marker at the beam's last node (``at="beam_end"``) or the head centre."""
        if at == "beam_end":
            return self.mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=self.beam.nodes[-1]))
        return self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=self.head,
                                                         localPosition=[0.0, 0.0, 0.0]))

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (magnitude; ``head.direction`` gives the sense)."""
        if not self.with_head:
            raise RuntimeError("this ANCF robot has no head and no rotor")
        self.mbs.SetObjectParameter(self.motor, "velocityOffset",
                                    self.p.head.direction * float(omega))

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:
        """Sparse LU: faster than dense, identical trajectory (bench/RESULTS.md, section "ANCF
        linear solver")."""
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse

    def _weight(self, body: int, grav: list[float]) -> None:
        m = self.mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        self.mbs.AddLoad(eii.LoadMassProportional(markerNumber=m, loadVector=grav))

    # ----------------------------------------------------------------------------------------
    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """:meth:`~cbh_exu.robots.foot.FootContact.head_rotor` from the head and rotor nodes."""
        if not self.with_head:
            raise RuntimeError("this ANCF robot has no head and no rotor")
        return self._head_rotor_at(self.i_head, self.i_rotor, q, qt)

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """The keys of :meth:`cbh_exu.robots.chain_tree.Robot.kinematics` for samples q, qt (T, n).

        ``nodes`` (T, N+2, 2): the N+1 beam nodes and, last, the head's far end (so that the last
        two rows are the head's extent, as for the Hencky chain); ``angles``/``omegas`` (T, N+1)
        are the nodal tangent angles and rates; ``com``/``com_v`` (T, N, 2) element midpoints.
        """
        q = np.atleast_2d(q)
        qt = np.atleast_2d(qt)
        x = q + self.q_ref[None, :]
        n_nodes = self.n_elements + 1
        bn = x[:, self.i_beam:self.i_head].reshape(-1, n_nodes, 4)
        bv = qt[:, self.i_beam:self.i_head].reshape(-1, n_nodes, 4)
        pos, sl = bn[..., :2], bn[..., 2:]
        vel, slv = bv[..., :2], bv[..., 2:]
        ang = np.unwrap(np.arctan2(sl[..., 1], sl[..., 0]), axis=1)
        om = (sl[..., 0] * slv[..., 1] - sl[..., 1] * slv[..., 0]) / np.sum(sl**2, axis=-1)
        le = self.geometry.element_length
        com = 0.5 * (pos[:, :-1] + pos[:, 1:]) + le / 8 * (sl[:, :-1] - sl[:, 1:])
        com_v = 0.5 * (vel[:, :-1] + vel[:, 1:]) + le / 8 * (slv[:, :-1] - slv[:, 1:])
        out = {"foot": q[:, 0:3], "foot_v": qt[:, 0:3], "angles": ang, "omegas": om,
               "com": com, "com_v": com_v, "n_segments": np.array(self.n_elements)}
        if not self.with_head:
            out["nodes"] = pos
            return out
        hc = x[:, self.i_head:self.i_head + 2]
        hphi = x[:, self.i_head + 2]
        eh = np.stack([np.cos(hphi), np.sin(hphi)], axis=-1)
        head_v = qt[:, self.i_head:self.i_head + 2]
        rphi = x[:, self.i_rotor + 2]
        er = np.stack([np.cos(rphi), np.sin(rphi)], axis=-1)
        r_om = qt[:, self.i_rotor + 2]
        out.update(
            nodes=np.concatenate([pos, (hc + 0.5 * self.head_length * eh)[:, None, :]], axis=1),
            head=hc, head_v=head_v, head_angle=hphi, head_omega=qt[:, self.i_head + 2],
            rotor_rel_angle=rphi - hphi - self.p.head.initial_angle,
            rotor_rel_omega=r_om - qt[:, self.i_head + 2],
            rotor=hc + self.p.head.rotor_radius_r * er,
            rotor_com=x[:, self.i_rotor:self.i_rotor + 2],
            rotor_com_v=qt[:, self.i_rotor:self.i_rotor + 2],
            rotor_abs_angle=rphi, rotor_abs_omega=r_om)
        return out

    def total_mass(self) -> float:
        """Mass of the whole robot [kg] (:func:`cbh_exu.beams.layout.robot_mass`: the elastic
        beam's length is its arc; without the head: foot and beam only)."""
        if self.with_head:
            return robot_mass(self.p, self.layout, self.geometry.arc_length)
        return float(self.p.foot.mass_M + self.section.rhoA * self.geometry.arc_length)

    def mass_matrix(self) -> np.ndarray:
        """The constant ODE2 mass matrix (ANCF cables and 2D rigid bodies have one)."""
        if getattr(self, "_mass", None) is None:
            if not self.mbs.systemIsConsistent:
                self.mbs.Assemble()
            solver = exu.MainSolverStatic()
            ss = exu.SimulationSettings()
            ss.solution.file.write = False
            solver.InitializeSolver(self.mbs, ss)
            solver.ComputeMassMatrix(self.mbs)
            self._mass = np.array(solver.GetSystemMassMatrix())
            solver.FinalizeSolver(self.mbs, ss)
        return self._mass

    def bending_stress(self, q: np.ndarray, kin: dict[str, np.ndarray] | None = None
                       ) -> BeamStress:
        """σ [Pa] at the Gauss points of every element, from the curvature of the nodal
        coordinates (:func:`cbh_exu.analysis.stress.ancf_stress`); ``kin`` is not needed."""
        d = self.p.design
        x = np.atleast_2d(q) + self.q_ref[None, :]
        n_nodes = self.geometry.n_elements + 1
        coords = x[:, self.i_beam:self.i_head].reshape(-1, n_nodes, 4)
        ref = self.q_ref[self.i_beam:self.i_head].reshape(n_nodes, 4)
        return ancf_stress(coords, ref, self.geometry.element_length, d.E, d.thickness)

    def energy(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Kinetic, gravitational and elastic energy [J] of samples q, qt (T, n).

        Kinetic: ½·q̇ᵀMq̇ (exact). Gravity: exact for the cubic beam. Elastic: ½·EA·ε² + ½·EI·Δκ²
        with ε, κ measured relative to the reference (Gauss quadrature, 5 points per element).
        """
        q = np.atleast_2d(q)
        qt = np.atleast_2d(qt)
        mm = self.mass_matrix()
        ke = 0.5 * np.einsum("ti,ij,tj->t", qt, mm, qt)
        g = self.p.sim.gravity_g
        x = q + self.q_ref[None, :]
        n_nodes = self.n_elements + 1
        bn = x[:, self.i_beam:self.i_head].reshape(-1, n_nodes, 4)
        le, ra = self.geometry.element_length, self.section.rhoA
        pe = g * self.p.foot.mass_M * x[:, 1]
        pe = pe + g * ra * np.sum(le / 2 * (bn[:, :-1, 1] + bn[:, 1:, 1])
                                  + le**2 / 12 * (bn[:, :-1, 3] - bn[:, 1:, 3]), axis=1)
        if self.with_head:
            m_rot = rotor_properties(self.p)[0]
            pe = pe + g * (self.head_mass * x[:, self.i_head + 1]
                           + m_rot * x[:, self.i_rotor + 1])
        el = self._strain_energy(bn)
        return {"kinetic": ke, "potential": pe, "elastic": el, "total": ke + pe + el}

    def _strain_energy(self, bn: np.ndarray) -> np.ndarray:
        ref = self.q_ref[self.i_beam:self.i_head].reshape(1, -1, 4)
        xi, w = np.polynomial.legendre.leggauss(5)
        xi, w = 0.5 * (xi + 1.0), 0.5 * w
        le = self.geometry.element_length
        sec = self.section

        def strains(c):
            r0, s0, r1, s1 = c[:, :-1, None, :2], c[:, :-1, None, 2:], c[:, 1:, None, :2], \
                c[:, 1:, None, 2:]
            x_ = xi[None, None, :, None]
            d1 = ((-6 * x_ + 6 * x_**2) * r0 + le * (1 - 4 * x_ + 3 * x_**2) * s0
                  + (6 * x_ - 6 * x_**2) * r1 + le * (-2 * x_ + 3 * x_**2) * s1) / le
            d2 = ((-6 + 12 * x_) * r0 + le * (-4 + 6 * x_) * s0 + (6 - 12 * x_) * r1
                  + le * (-2 + 6 * x_) * s1) / le**2
            nrm = np.hypot(d1[..., 0], d1[..., 1])
            kap = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / nrm**2
            return nrm - 1.0, kap

        eps, kap = strains(bn)
        eps0, kap0 = strains(ref)
        dens = 0.5 * sec.EA * (eps - eps0) ** 2 + 0.5 * sec.EI * (kap - kap0) ** 2
        return le * np.sum(dens * w[None, None, :], axis=(1, 2))

    def node_points(self, q: np.ndarray, per_element: int = 8) -> np.ndarray:
        """Points along the deformed beam (T, N·per_element+1, 2) for plots."""
        q = np.atleast_2d(q)
        x = q + self.q_ref[None, :]
        bn = x[:, self.i_beam:self.i_head].reshape(-1, self.n_elements + 1, 4)
        xi = np.linspace(0.0, 1.0, per_element + 1)[:-1]
        pts = [hermite_points(bn[:, j, :2], bn[:, j, 2:], bn[:, j + 1, :2], bn[:, j + 1, 2:],
                              self.geometry.element_length, xi) for j in range(self.n_elements)]
        return np.concatenate(pts + [bn[:, -1:, :2]], axis=1)
