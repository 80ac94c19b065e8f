"""Assembly of the hopper (foot, beam chain, head, rotor, ground contact) into one Exudyn system.

Frames and coordinates (decided here, used everywhere):

- The model is planar. It lives in Exudyn's x-y plane: Exudyn's X is the report's x (forward),
  Exudyn's Y is the report's z (height); outputs use the report's names (x, z). Angles are
  counter-clockwise in the (x right, z up) view, i.e. about Exudyn's +Z axis (the report's -y).
- Chain models are one minimal-coordinate ``ObjectKinematicTree`` with coordinates
  ``q = [x_foot, z_foot, pitch_foot, β_0 … β_{N-1}, φ_rotor]``: the foot's middle (where the beam is
  clamped, on the plate's underside) and pitch, the beam joints' deviations from their rest
  angles (q = 0 is the stress-free shape), and the rotor angle relative to the head.
- Beam joint springs/dampers and the rotor's P speed controller T = k_ctrl·(ω_des − ω) are the
  tree's joint P/D terms (evaluated in C++); the ground contact is the tree's Python force user
  function (a generalized load), evaluated from q and q̇ directly, for the report's law in
  :mod:`cbh_exu.contact`. Its discrete state advances in a post-step function (see
  ``sim.contact_update`` in :mod:`cbh_exu.simulation.run` for the event-consistent option).
- This is ``beam.formulation = "tree"``; :mod:`cbh_exu.robots.chain_bodies` assembles the same
  chain from rigid bodies and joints in redundant coordinates ("bodies"). Both share the contact
  (:class:`FootContact`, also used by the ANCF robot), the rotor properties and the energy
  (:func:`chain_energy`).
- Initial state: the undeformed robot at rest with the foot plate on the ground (z = 0), the
  rotor at ``head.initial_speed``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from ..beams.registry import chain_beam
from .chain_base import FootContactRobot
from .parts import rotor_outputs, rotor_properties

if TYPE_CHECKING:
    from ..beams.chain import ChainBeam
    from ..params import HopperParams

N_BASE = 3  # x, z, pitch of the foot
FOOT_LINK = 2  # the tree's link carrying the foot's pitch (x, z prismatic links come first)


class Robot(FootContactRobot):
    """One hopper as an Exudyn system; holds the contact states and the kinematics of its q."""

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None):
        super().__init__(p, beam)
        n_seg = self.beam.n_segments
        self.i_beam = N_BASE
        self.i_rotor = N_BASE + n_seg
        self.n = self.i_rotor + 1
        self._build()

    # ----------------------------------------------------------------------------------------
    def _build(self) -> None:
        p, b, mbs = self.p, self.beam, self.mbs
        n_seg = b.n_segments
        jt = exu.JointType
        joint_types = [jt.PrismaticX, jt.PrismaticY, jt.RevoluteZ] + [jt.RevoluteZ] * (n_seg + 1)
        parents = list(range(-1, self.n - 1))
        eye = np.eye(3)
        transforms = [eye, eye, eye]
        offsets = [np.zeros(3)] * 3
        masses = [0.0, 0.0, p.foot.mass_M]
        coms = [np.zeros(3)] * 3
        inertias = [np.zeros((3, 3)), np.zeros((3, 3)), np.diag([0.0, 0.0, p.foot.pitch_inertia])]
        for i in range(n_seg):
            transforms.append(_rot_z(b.rest_angles[i]))
            offsets.append(np.zeros(3) if i == 0 else np.array([b.lengths[i - 1], 0.0, 0.0]))
            m, inertia = b.masses[i], b.inertias[i]
            if i == n_seg - 1:  # the head mass M_top, distributed on the top element
                m = m + p.head.mass_top_M
                inertia = inertia + p.head.mass_top_M * b.lengths[i] ** 2 / 12.0
            masses.append(m)
            coms.append(np.array([0.5 * b.lengths[i], 0.0, 0.0]))
            inertias.append(np.diag([0.0, inertia, inertia]))
        m_rot, c_rot, i_rot = rotor_properties(p)
        transforms.append(_rot_z(p.head.initial_angle))
        offsets.append(np.array([0.5 * b.lengths[-1], 0.0, 0.0]))
        masses.append(m_rot)
        coms.append(np.array([c_rot, 0.0, 0.0]))
        inertias.append(np.diag([0.0, i_rot, i_rot]))

        k = np.zeros(self.n)
        d = np.zeros(self.n)
        k[self.i_beam:self.i_rotor] = b.stiffness
        d[self.i_beam:self.i_rotor] = b.damping
        d[self.i_rotor] = p.head.gain_k_ctrl
        v_off = np.zeros(self.n)
        v_off[self.i_rotor] = p.head.direction * p.design.omega

        v0 = np.zeros(self.n)
        v0[self.i_rotor] = p.head.direction * p.head.initial_speed
        self.node = mbs.AddNode(eii.NodeGenericODE2(
            referenceCoordinates=[0.0] * self.n, initialCoordinates=[0.0] * self.n,
            initialCoordinates_t=list(v0), numberOfODE2Coordinates=self.n))
        self.tree = mbs.AddObject(eii.ObjectKinematicTree(
            nodeNumber=self.node, jointTypes=joint_types, linkParents=parents,
            jointTransformations=exu.Matrix3DList(transforms),
            jointOffsets=exu.Vector3DList(offsets),
            linkInertiasCOM=exu.Matrix3DList(inertias), linkCOMs=exu.Vector3DList(coms),
            linkMasses=masses, gravity=[0.0, -p.sim.gravity_g, 0.0],
            jointPControlVector=list(k), jointDControlVector=list(d),
            jointPositionOffsetVector=[0.0] * self.n, jointVelocityOffsetVector=list(v_off),
            visualization=eii.VObjectKinematicTree(show=False)))
        self._init_contact(self.n)

    # -- the clamped structure (:func:`cbh_exu.analysis.structure.clamped`)
    # ----------------------------
    @classmethod
    def clamped_model(cls, p: HopperParams, *, head: bool = True) -> Robot:
        """The robot of ``p`` for the structure analyses: always the kinematic tree (the same
        physics as ``bodies``, and minimal coordinates); without ``head`` the head segment's own
        chord mass is off as well (the bare beam)."""
        q = p.replace(beam={"formulation": "tree"})
        beam = chain_beam(q)
        if not head:
            masses, inertias = beam.masses.copy(), beam.inertias.copy()
            masses[-1], inertias[-1] = 0.0, 0.0
            beam = replace(beam, masses=masses, inertias=inertias)
        return cls(q, beam)

    def clamp(self, ground: int) -> None:
        """Fix the foot's x, z, pitch and the rotor angle relative to the head to the ground
        coordinate marker ``ground`` (coordinate constraints on the tree's node)."""
        for c in (0, 1, 2, self.i_rotor):
            m = self.mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=c))
            self.mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[ground, m]))

    @property
    def beam_end_node(self) -> int:
        """Index in :meth:`kinematics`' ``nodes`` of the elastic beam's end (the head base)."""
        return self.beam.beam_end_segment + 1

    def load_marker(self, at: str) -> int:
        """A position marker at the beam's end (``at="beam_end"``) or the head centre (else):
        the far end of the last elastic segment, or the middle of the head segment."""
        b = self.beam
        seg = b.beam_end_segment if at == "beam_end" else b.n_segments - 1
        local = b.lengths[seg] if at == "beam_end" else 0.5 * b.lengths[seg]
        return self.mbs.AddMarker(eii.MarkerKinematicTreeRigid(
            objectNumber=self.tree, linkNumber=self.i_beam + seg, localPosition=[local, 0.0, 0.0]))

    def _add_contact_load(self) -> None:
        self.mbs.SetObjectParameter(self.tree, "forceUserFunction", self.contact_user_function)

    def foot_marker(self, local_x: float) -> int:
        return self.mbs.AddMarker(eii.MarkerKinematicTreeRigid(
            objectNumber=self.tree, linkNumber=FOOT_LINK, localPosition=[local_x, 0.0, 0.0],
            visualization=eii.VMarkerKinematicTreeRigid(show=False)))

    def hold_rotor(self) -> int:
        """Hold the rotor's coordinate (its angle relative to the head) at its initial value: a
        coordinate constraint to a ground node (static solve with the rotor at rest,
        :func:`cbh_exu.simulation.start.static_equilibrium`); returns the constraint."""
        mbs = self.mbs
        ground = mbs.AddNode(eii.NodePointGround(visualization=eii.VNodePointGround(show=False)))
        mg = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
        m = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=self.i_rotor))
        return mbs.AddObject(eii.CoordinateConstraint(
            markerNumbers=[mg, m], visualization=eii.VCoordinateConstraint(show=False)))

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (magnitude; ``head.direction`` gives the sense)."""
        mbs = self.mbs
        v_off = np.array(mbs.GetObjectParameter(self.tree, "jointVelocityOffsetVector"))
        v_off[self.i_rotor] = self.p.head.direction * float(omega)
        mbs.SetObjectParameter(self.tree, "jointVelocityOffsetVector", list(v_off))

    # ----------------------------------------------------------------------------------------
    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Positions and velocities of the robot's parts for samples q, qt of shape (T, n).

        Returns arrays: ``foot``/``foot_v`` (T, 3) x, z, pitch of the foot's middle and their
        rates, ``rotor_rel_angle``/``rotor_rel_omega`` (T,) rotor angle and speed relative to the
        head, ``nodes`` (T, N+1, 2) beam joint positions, ``angles`` (T, N) absolute
        segment angles, ``omegas`` (T, N) their rates, ``com``/``com_v`` (T, N, 2) segment centres
        and velocities, ``head`` (T, 2) head centre, ``rotor`` (T, 2) rotor mass position,
        ``rotor_com``/``rotor_com_v`` (T, 2), ``rotor_abs_angle``/``rotor_abs_omega`` (T,).
        """
        q = np.atleast_2d(q)
        qt = np.atleast_2d(qt)
        b = self.beam
        n_seg = b.n_segments
        ang = q[:, 2:3] + np.cumsum(b.rest_angles[None, :] + q[:, self.i_beam:self.i_rotor], axis=1)
        om = qt[:, 2:3] + np.cumsum(qt[:, self.i_beam:self.i_rotor], axis=1)
        e = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        ep = np.stack([-np.sin(ang), np.cos(ang)], axis=-1)
        seg = b.lengths[None, :, None] * e
        seg_v = b.lengths[None, :, None] * om[..., None] * ep
        base = q[:, None, 0:2]
        base_v = qt[:, None, 0:2]
        nodes = np.concatenate([base, base + np.cumsum(seg, axis=1)], axis=1)
        nodes_v = np.concatenate([base_v, base_v + np.cumsum(seg_v, axis=1)], axis=1)
        com = nodes[:, :-1] + 0.5 * seg
        com_v = nodes_v[:, :-1] + 0.5 * seg_v
        head = com[:, -1]
        head_v = com_v[:, -1]
        r_ang = ang[:, -1] + self.p.head.initial_angle + q[:, self.i_rotor]
        r_om = om[:, -1] + qt[:, self.i_rotor]
        return {
            "foot": q[:, 0:3], "foot_v": qt[:, 0:3],
            "rotor_rel_angle": q[:, self.i_rotor], "rotor_rel_omega": qt[:, self.i_rotor],
            "nodes": nodes, "angles": ang, "omegas": om, "com": com, "com_v": com_v,
            "head": head, "head_v": head_v, **rotor_outputs(self.p, head, head_v, r_ang, r_om),
            "rotor_abs_angle": r_ang, "rotor_abs_omega": r_om, "n_segments": np.array(n_seg),
        }

def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
