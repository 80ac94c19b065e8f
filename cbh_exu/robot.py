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
  ``sim.contact_update`` in :mod:`cbh_exu.simulation` for the event-consistent option).
- This is ``beam.formulation = "tree"``; :mod:`cbh_exu.robot_bodies` assembles the same chain from
  rigid bodies and joints in redundant coordinates ("bodies"). Both share the contact
  (:class:`FootContact`, also used by the ANCF robot), the rotor properties and the energy
  (:func:`chain_energy`).
- Initial state: the undeformed robot at rest with the foot plate on the ground (z = 0), the
  rotor at ``head.initial_speed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from . import contact as cl
from .beams.chain import ChainBeam, chain_beam, rigid_chain
from .params import HopperParams

N_BASE = 3  # x, z, pitch of the foot


@dataclass
class ContactPoint:
    """A contact point on the foot plate's underside: local x [m] and the corners it carries."""

    local_x: float
    corners: int
    state: cl.ContactState = field(default_factory=cl.ContactState)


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


def rotor_properties(p: HopperParams) -> tuple[float, float, float]:
    """Mass [kg], centre-of-mass radius [m], inertia about that centre [kg·m²]: rotor + link."""
    h = p.head
    m = h.rotor_mass_m + h.link_mass_m
    r = h.rotor_radius_r
    c = (h.rotor_mass_m * r + h.link_mass_m * r / 2.0) / m if m > 0 else 0.0
    inertia_axis = h.rotor_mass_m * r**2 + h.link_mass_m * r**2 / 3.0
    return m, c, inertia_axis - m * c**2


def contact_constants(p: HopperParams) -> tuple[float, ...]:
    """The contact law's constants as the inlined user function uses them (negated once: exact)."""
    pc = p.contact
    return (-pc.k_z, pc.d_z, pc.stickyness, -pc.mu_slide, -pc.k_xy, pc.d_xy)


def rotor_outputs(p: HopperParams, head: np.ndarray, head_v: np.ndarray, r_ang: np.ndarray,
                  r_om: np.ndarray) -> dict[str, np.ndarray]:
    """Rotor mass position, rotor centre of mass and its velocity from the head and rotor angle."""
    _, c_rot, _ = rotor_properties(p)
    er = np.stack([np.cos(r_ang), np.sin(r_ang)], axis=-1)
    erp = np.stack([-np.sin(r_ang), np.cos(r_ang)], axis=-1)
    return {"rotor": head + p.head.rotor_radius_r * er, "rotor_com": head + c_rot * er,
            "rotor_com_v": head_v + c_rot * r_om[:, None] * erp}


def chain_energy(p: HopperParams, beam: ChainBeam, kin: dict[str, np.ndarray]
                 ) -> dict[str, np.ndarray]:
    """Kinetic, gravitational and elastic energy [J] of a chain robot from its kinematics.

    Uses only :meth:`Robot.kinematics` keys (foot pose and rates, segment centres, absolute
    segment angles and rates, rotor centre of mass and absolute rate), so every chain formulation
    shares it; the joint deviations are the differences of the absolute angles minus the rest
    angles.
    """
    g = p.sim.gravity_g
    foot, foot_v = kin["foot"], kin["foot_v"]
    m_seg = beam.masses.copy()
    i_seg = beam.inertias.copy()
    m_seg[-1] += p.head.mass_top_M
    i_seg[-1] += p.head.mass_top_M * beam.lengths[-1] ** 2 / 12.0
    m_rot, _, i_rot = rotor_properties(p)
    ke = 0.5 * p.foot.mass_M * (foot_v[:, 0] ** 2 + foot_v[:, 1] ** 2)
    ke += 0.5 * p.foot.pitch_inertia * foot_v[:, 2] ** 2
    ke += 0.5 * np.sum(m_seg * np.sum(kin["com_v"] ** 2, axis=-1) + i_seg * kin["omegas"] ** 2,
                       axis=1)
    ke += 0.5 * m_rot * np.sum(kin["rotor_com_v"] ** 2, axis=-1)
    ke += 0.5 * i_rot * kin["rotor_abs_omega"] ** 2
    pe = g * (p.foot.mass_M * foot[:, 1] + np.sum(m_seg * kin["com"][..., 1], axis=1)
              + m_rot * kin["rotor_com"][:, 1])
    dev = np.diff(np.concatenate([foot[:, 2:3], kin["angles"]], axis=1), axis=1)
    dev -= beam.rest_angles[None, :]
    el = 0.5 * np.sum(beam.stiffness * dev**2, axis=1)
    return {"kinetic": ke, "potential": pe, "elastic": el, "total": ke + pe + el}


class FootContact:
    """The ground contact of a robot whose ``q[0:3]`` are the foot's x, z, pitch (reference 0).

    Shared by every robot (the chain formulations :class:`Robot` and
    :class:`cbh_exu.robot_bodies.BodyChainRobot`, and :class:`cbh_exu.robot_ancf.AncfRobot`): the
    contact points and their states, the inlined generalized contact load on the foot's three
    coordinates (:meth:`_contact_user_function`) or its symbolic (C++) counterpart, the per-step
    state update and the contact forces. Subclasses set ``p``, ``points``, ``mbs`` and ``n``,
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
            from .contact_symbolic import SymbolicContact

            self.symbolic_contact = SymbolicContact(self)
        else:
            self._add_contact_load()

    def _add_contact_load(self) -> None:
        """Register :meth:`_contact_user_function` as a generalized load on the foot coordinates:
        here on the foot body's node ``foot_node`` (x, z, φ); the kinematic tree overrides it."""
        self.contact_object = self.mbs.AddObject(eii.ObjectGenericODE2(
            nodeNumbers=[self.foot_node], forceUserFunction=self._contact_user_function,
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

    def _contact_user_function(self, mbs, t, itemNumber, q, q_t):  # noqa: N803 (Exudyn's names)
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

    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """Head centre x, z [m] and the rotor's angle [rad] and speed [rad/s] relative to the head
        (``kinematics`` keys ``head``, ``rotor_rel_angle``, ``rotor_rel_omega``) of one state."""
        kin = self.kinematics(q, qt)
        return (float(kin["head"][0, 0]), float(kin["head"][0, 1]),
                float(np.ravel(kin["rotor_rel_angle"])[0]),
                float(np.ravel(kin["rotor_rel_omega"])[0]))

    def _head_rotor_at(self, ih: int, ir: int, q: np.ndarray, qt: np.ndarray
                       ) -> tuple[float, float, float, float]:
        """:meth:`head_rotor` for robots whose head and rotor are rigid-body nodes (x, z, φ) at
        coordinate indices ``ih``, ``ir`` (displacements from :attr:`q_ref`): no kinematics pass."""
        r = self.q_ref
        rel = (r[ir + 2] + q[ir + 2]) - (r[ih + 2] + q[ih + 2]) - self.p.head.initial_angle
        return (float(r[ih] + q[ih]), float(r[ih + 1] + q[ih + 1]), float(rel),
                float(qt[ir + 2] - qt[ih + 2]))


class FootContactRobot(FootContact):
    """A chain hopper (rigid or Hencky chain): the contact of :class:`FootContact` and the chain.

    Base of the chain formulations :class:`Robot` (kinematic tree) and
    :class:`cbh_exu.robot_bodies.BodyChainRobot` (bodies and joints).
    """

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None):
        self.p = p
        self.beam = beam if beam is not None else rigid_chain(p)
        self.points = foot_contact_points(p)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()

    def total_mass(self) -> float:
        """Mass of the whole robot [kg]."""
        m_rot, _, _ = rotor_properties(self.p)
        return float(self.p.foot.mass_M + self.beam.masses.sum() + self.p.head.mass_top_M + m_rot)

    def energy(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Kinetic, gravitational and elastic energy [J] of samples q, qt (T, n)."""
        return chain_energy(self.p, self.beam, self.kinematics(q, qt))

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:  # noqa: B027 -- optional hook
        """Settings this formulation needs on top of :func:`cbh_exu.simulation.solver_settings`
        (none by default)."""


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

    def _add_contact_load(self) -> None:
        self.mbs.SetObjectParameter(self.tree, "forceUserFunction", self._contact_user_function)

    def foot_marker(self, local_x: float) -> int:
        from .contact_symbolic import FOOT_LINK

        return self.mbs.AddMarker(eii.MarkerKinematicTreeRigid(
            objectNumber=self.tree, linkNumber=FOOT_LINK, localPosition=[local_x, 0.0, 0.0],
            visualization=eii.VMarkerKinematicTreeRigid(show=False)))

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


def build_robot(p: HopperParams):
    """The robot for ``beam.kind`` and ``beam.formulation``.

    Chain models (rigid_chain, hencky_chain) are a minimal-coordinate kinematic tree
    (:class:`Robot`, formulation "tree") or rigid bodies with joints in redundant coordinates
    (:class:`cbh_exu.robot_bodies.BodyChainRobot`, formulation "bodies"); ANCF is always bodies.

    Every robot offers the interface the simulation, metrics and FMU rely on: ``mbs``, ``n``,
    ``points`` (contact points with their states), ``contact_forces(q, qt)``,
    ``update_contact_states(q, qt)``, ``reset_contact_states(q)``, ``kinematics(q, qt)``,
    ``energy(q, qt)``, ``total_mass()``, ``set_omega_command(omega)`` and optionally
    ``adjust_settings(ss)`` (solver settings the formulation needs).
    """
    kind = p.beam.kind
    if kind == "ancf":
        from .robot_ancf import AncfRobot

        return AncfRobot(p)
    if kind not in ("rigid_chain", "hencky_chain"):
        raise ValueError(f"beam.kind '{kind}' is unknown"
                         " (allowed: rigid_chain, hencky_chain, ancf)")
    beam = chain_beam(p)
    formulation = getattr(p.beam, "formulation", "tree")
    if formulation == "tree":
        return Robot(p, beam)
    if formulation == "bodies":
        from .robot_bodies import BodyChainRobot

        return BodyChainRobot(p, beam)
    raise ValueError(f"beam.formulation '{formulation}' is unknown (allowed: tree, bodies)")


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
