"""Prototype (issue 6): the rigid chain as 2D rigid bodies in redundant coordinates.

Same physics as :class:`cbh_exu.robot.Robot` (the minimal-coordinate kinematic tree), different
coordinates: foot, each chain element and the rotor are ``ObjectRigidBody2D`` bodies (constant
mass matrices), joined by ``ObjectJointRevolute2D`` at the element ends; the joint
springs/dampers are ``ObjectConnectorCoordinateSpringDamper`` on the rotation coordinates of
neighbouring bodies (each body's reference rotation is its rest absolute angle, so offset 0 is the
rest turning angle); the rotor's P speed controller is an
``ObjectConnectorCoordinateSpringDamperExt`` (stiffness 0, damping k_ctrl, velocity offset
ω_des); the head mass M_top sits on the top element; gravity is ``LoadMassProportional``; the
contact is either

- ``generic``: one ``ObjectGenericODE2`` on the foot node whose ``forceUserFunction`` is
  robot.py's inlined contact law (one Python call per residual, q = foot x, z, pitch), or
- ``cartesian``: one ``ObjectConnectorCartesianSpringDamper`` from the ground to each contact point
  with a Python ``springForceUserFunction`` calling :func:`cbh_exu.contact.force`.

The contact state advances once per accepted step in a post-step function, exactly as in
:class:`cbh_exu.simulation.Simulation`.

    PYTHONPATH=. python bench/proto_bodies.py validate   # tree vs bodies, tight Newton
    PYTHONPATH=. python bench/proto_bodies.py time        # 10 s runs, median of 5

Findings (Table 4.1 design, ω = 20, N = 16, dt = 1e-3, ρ∞ = 0.8, 2-core shared machine):

- Timing, default tolerances (rel 1e-4), median of 5 10-s runs, CPU ≈ wall:
  tree modified Newton 1.38 s (4.56 it/step, 137 µs/step); tree full Newton 4.51 s (1.42 it/step);
  bodies modified Newton 0.69–0.77 s (2.90 it/step, 69–77 µs/step); bodies full Newton 1.14 s
  (1.03 it/step); bodies with the dense solver 0.93 s. Without recording, interleaved runs:
  tree 1.25 s vs bodies 0.68 s CPU = 1.84×. generic vs cartesian contact: same iterations and
  trajectory, same time within noise. reuseConstantMassMatrix: a few %; index 2 (needs Newmark):
  4.2 it/step, slower.
- Floor: the body system with the foot held by a C++ spring (no Python contact, no post step)
  costs 47 µs/step (2.45 it/step, ≈ 19 µs per Newton iteration for 54 ODE2 + 36 AE unknowns), so
  a 10 s run cannot go below ≈ 0.45 s this way; the 0.2 s target needs ≤ 20 µs per step.
- Agreement (tight Newton 1e-10): over 0.5 s at dt = 1e-3 the foot differs by |Δx| 6.6e-5 m,
  |Δz| 1.2e-4 m, |Δpitch| 9.9e-4 rad (first 30 ms: 9.5e-7 m / 2.5e-6 m); at dt = 1e-4 by
  9.4e-8 m / 1.0e-7 m / 8.7e-7 rad: the same solution, different discretization errors. At
  dt = 1e-3 each is ~1e-4 m from the dt = 1e-4 tree (tree 3.4e-4 / 1.8e-4 m, bodies 2.8e-4 /
  6.4e-5 m). 10 s speed: tree 0.101461, bodies 0.101713 m/s (0.25 %).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from cbh_exu import contact as cl
from cbh_exu.beams.chain import ChainBeam, rigid_chain
from cbh_exu.params import HopperParams
from cbh_exu.robot import foot_contact_points, rotor_properties
from cbh_exu.simulation import Simulation, solver_settings


class BodyChain:
    """The hopper as rigid bodies + joints; node 0 is the foot (reference 0: q[0:3] = x, z, φ)."""

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None, contact: str = "generic"):
        self.p = p
        self.beam = beam if beam is not None else rigid_chain(p)
        self.points = foot_contact_points(p)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.contact = contact
        self._build()

    def _body(self, ref, mass, inertia, v0=(0.0, 0.0, 0.0)):
        mbs = self.mbs
        node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=list(ref),
                                               initialVelocities=list(v0),
                                               visualization=eii.VNodeRigidBody2D(show=False)))
        body = mbs.AddObject(eii.ObjectRigidBody2D(nodeNumber=node, mass=mass, inertia=inertia,
                                                   visualization=eii.VObjectRigidBody2D(show=False)))
        m = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=m, loadVector=[0.0, -self.p.sim.gravity_g,
                                                                        0.0]))
        return node, body

    def _pos_marker(self, body, x):
        return self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body,
                                                         localPosition=[x, 0.0, 0.0]))

    def _rot_marker(self, node):
        return self.mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=2))

    def _build(self) -> None:
        p, b, mbs = self.p, self.beam, self.mbs
        n_seg = b.n_segments
        self.foot_node, self.foot = self._body([0.0, 0.0, 0.0], p.foot.mass_M,
                                               p.foot.pitch_inertia)
        self.nodes, self.bodies = [self.foot_node], [self.foot]
        theta = np.cumsum(b.rest_angles)  # rest absolute angles (foot pitch 0)
        self.theta_ref = theta
        start = np.zeros(2)
        prev_body, prev_node, prev_x = self.foot, self.foot_node, 0.0
        self.seg_ref = []
        for i in range(n_seg):
            li = b.lengths[i]
            e = np.array([math.cos(theta[i]), math.sin(theta[i])])
            com = start + 0.5 * li * e
            m, inertia = b.masses[i], b.inertias[i]
            if i == n_seg - 1:
                m = m + p.head.mass_top_M
                inertia = inertia + p.head.mass_top_M * li**2 / 12.0
            node, body = self._body([com[0], com[1], theta[i]], m, inertia)
            self.seg_ref.append((com[0], com[1], theta[i]))
            mbs.AddObject(eii.ObjectJointRevolute2D(
                markerNumbers=[self._pos_marker(prev_body, prev_x),
                               self._pos_marker(body, -0.5 * li)],
                visualization=eii.VObjectJointRevolute2D(show=False)))
            mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(
                markerNumbers=[self._rot_marker(prev_node), self._rot_marker(node)],
                stiffness=float(b.stiffness[i]), damping=float(b.damping[i]), offset=0.0,
                visualization=eii.VObjectConnectorCoordinateSpringDamper(show=False)))
            self.nodes.append(node)
            self.bodies.append(body)
            prev_body, prev_node, prev_x = body, node, 0.5 * li
            start = start + li * e
        h = p.head
        m_rot, c_rot, i_rot = rotor_properties(p)
        self.c_rot = c_rot
        head = np.array(self.seg_ref[-1][:2])
        ang = theta[-1] + h.initial_angle
        er = np.array([math.cos(ang), math.sin(ang)])
        w0 = h.direction * h.initial_speed
        rc = head + c_rot * er
        self.rotor_node, self.rotor = self._body(
            [rc[0], rc[1], ang], m_rot, i_rot, (-w0 * c_rot * er[1], w0 * c_rot * er[0], w0))
        self.top_node = prev_node
        mbs.AddObject(eii.ObjectJointRevolute2D(
            markerNumbers=[self._pos_marker(prev_body, 0.0), self._pos_marker(self.rotor, -c_rot)],
            visualization=eii.VObjectJointRevolute2D(show=False)))
        mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamperExt(
            markerNumbers=[self._rot_marker(prev_node), self._rot_marker(self.rotor_node)],
            stiffness=0.0, damping=h.gain_k_ctrl, velocityOffset=h.direction * p.design.omega,
            visualization=eii.VObjectConnectorCoordinateSpringDamperExt(show=False)))
        self.n_nodes = len(self.nodes) + 1
        self.n = 3 * self.n_nodes
        pc = p.contact
        self._contact_consts = (-pc.k_z, pc.d_z, pc.stickyness, -pc.mu_slide, -pc.k_xy, pc.d_xy)
        self._force = np.zeros(3)
        self._zero_force = np.zeros(3)
        if self.contact == "generic":
            mbs.AddObject(eii.ObjectGenericODE2(
                nodeNumbers=[self.foot_node], forceUserFunction=self._contact_generic,
                visualization=eii.VObjectGenericODE2(show=False)))
        else:
            ground = mbs.AddObject(eii.ObjectGround(visualization=eii.VObjectGround(show=False)))
            m_ground = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground,
                                                            localPosition=[0.0, 0.0, 0.0]))
            self._index = {}
            for j, pt in enumerate(self.points):
                o = mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
                    markerNumbers=[m_ground, self._pos_marker(self.foot, pt.local_x)],
                    stiffness=[0.0] * 3, damping=[0.0] * 3,
                    springForceUserFunction=self._contact_cartesian,
                    visualization=eii.VObjectConnectorCartesianSpringDamper(show=False)))
                self._index[int(o)] = j

    # ------------------------------------------------------------------------------------------
    def _contact_generic(self, mbs, t, itemNumber, q, q_t):  # noqa: N803
        """robot.Robot._contact_user_function, verbatim (q = foot x, z, pitch)."""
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

    def _contact_cartesian(self, mbs, t, itemNumber, displacement, velocity,  # noqa: N803
                           stiffness, damping, offset):
        pt = self.points[self._index[itemNumber]]
        fx, fz = cl.force(displacement[0], displacement[1], velocity[0], velocity[1], pt.state,
                          self.p.contact)
        return [-pt.corners * fx, -pt.corners * fz, 0.0]

    def _points_kinematics(self, q, qt):
        q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
        u0, u1, u2 = float(qt[0]), float(qt[1]), float(qt[2])
        c, s = math.cos(q2), math.sin(q2)
        return [(pt, q0 + pt.local_x * c, q1 + pt.local_x * s, u0 - pt.local_x * s * u2,
                 u1 + pt.local_x * c * u2) for pt in self.points]

    def update_contact_states(self, q, qt) -> None:
        pc = self.p.contact
        for pt, x, z, vx, vz in self._points_kinematics(q, qt):
            pt.state = cl.update_state(x, z, vx, vz, pt.state, pc)

    def reset_contact_states(self, q) -> None:
        for pt, x, _, _, _ in self._points_kinematics(q, np.zeros(3)):
            pt.state = cl.ContactState(False, False, x)


# ----------------------------------------------------------------------------------------------
def body_settings(p: HopperParams, n_steps: int, *, full_newton=False, sparse=True,
                  reuse_mass=True, index2=False, loads_jac=0) -> exu.SimulationSettings:
    ss = solver_settings(p, n_steps)
    ti = ss.timeIntegration
    ti.reuseConstantMassMatrix = reuse_mass
    ti.newton.useModifiedNewton = not full_newton
    ti.generalizedAlpha.useIndex2Constraints = index2
    ti.generalizedAlpha.useNewmark = index2  # Exudyn allows index 2 only with Newmark
    ti.computeLoadsJacobian = loads_jac
    ss.linearSolver.solverType = (exu.LinearSolverType.EigenSparse if sparse
                                  else exu.LinearSolverType.EXUdense)
    return ss


def run_bodies(p: HopperParams, contact="generic", record=True, **settings):
    """10 s (p.sim.t_end) run of the body chain; returns foot trajectory, speed, counts, times."""
    r = BodyChain(p, contact=contact)
    mbs = r.mbs
    n_steps = max(1, int(round(p.sim.t_end / p.sim.dt)))
    rec = []
    state = {"t_last": 0.0, "steps": 0}

    def post_step(mbs, t):
        if t <= state["t_last"]:
            return True
        state["t_last"] = t
        sd = mbs.systemData
        q = sd.GetODE2Coordinates()
        qt = sd.GetODE2Coordinates_t()
        state["steps"] += 1
        r.update_contact_states(q, qt)
        if record:
            rec.append((t, q[0], q[1], q[2]))
        return True

    mbs.SetPostStepUserFunction(post_step)
    mbs.Assemble()
    q0 = mbs.systemData.GetODE2Coordinates()
    r.reset_contact_states(q0)
    rec.append((0.0, q0[0], q0[1], q0[2]))
    ss = body_settings(p, n_steps, **settings)
    solver = exu.MainSolverImplicitSecondOrder()
    c0, t0 = time.process_time(), time.perf_counter()
    ok = solver.SolveSystem(mbs, ss)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    traj = np.array(rec)
    return {"ok": ok and state["steps"] >= n_steps, "traj": traj, "wall": wall, "cpu": cpu,
            "steps": state["steps"], "newton": int(solver.it.newtonStepsCount),
            "jac": int(getattr(solver.it, "newtonJacobiCount", -1)), "robot": r}


def run_tree(p: HopperParams, full_newton=False):
    sim = Simulation(p)
    settings = solver_settings(p, sim.n_steps)
    settings.timeIntegration.newton.useModifiedNewton = not full_newton
    solver = exu.MainSolverImplicitSecondOrder()
    c0, t0 = time.process_time(), time.perf_counter()
    ok = solver.SolveSystem(sim.robot.mbs, settings)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    tr = sim.trajectory()
    traj = np.column_stack([tr.t, tr.q[:, 0:3]])
    return {"ok": ok and sim._step >= sim.n_steps, "traj": traj, "wall": wall, "cpu": cpu,
            "steps": sim._step, "newton": int(solver.it.newtonStepsCount),
            "jac": int(getattr(solver.it, "newtonJacobiCount", -1))}


def speed(traj: np.ndarray, p: HopperParams) -> float:
    """Forward speed over the last ``sim.speed_window`` seconds (as metrics: distance/time)."""
    t, x = traj[:, 0], traj[:, 1]
    t0 = t[-1] - p.sim.speed_window
    i = int(np.searchsorted(t, t0 - 1e-12))
    return float((x[-1] - x[i]) / (t[-1] - t[i]))


def compare(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float, int]:
    """Max |difference| of x, z, pitch at the step ends both trajectories share."""
    ka = np.round(a[:, 0] * 1e9).astype(np.int64)
    kb = np.round(b[:, 0] * 1e9).astype(np.int64)
    _, ia, ib = np.intersect1d(ka, kb, return_indices=True)
    d = np.abs(a[ia, 1:] - b[ib, 1:]).max(axis=0)
    return float(d[0]), float(d[1]), float(d[2]), len(ia)


def design(**sim) -> HopperParams:
    return HopperParams().replace(design={"omega": 20.0}, sim=sim)


def validate(a) -> None:
    tight = {"newton_rel_tol": 1e-10, "newton_abs_tol": 1e-10}
    for dt in a.dts:
        p = design(t_end=a.t_short, dt=dt, **tight)
        tr = run_tree(p)["traj"]
        for contact in a.contacts:
            bo = run_bodies(p, contact=contact)["traj"]
            d = compare(tr, bo)
            print(f"dt={dt:g} contact={contact}: max |dx| {d[0]:.3e} m, |dz| {d[1]:.3e} m,"
                  f" |dpitch| {d[2]:.3e} rad over {p.sim.t_end:g} s at {d[3]} common step ends"
                  f" (max |x| {np.abs(tr[:, 1]).max():.3e} m, max z {tr[:, 2].max():.3e} m)",
                  flush=True)
    p = design(t_end=10.0, **tight)
    vt = speed(run_tree(p)["traj"], p)
    for contact in a.contacts:
        vb = speed(run_bodies(p, contact=contact)["traj"], p)
        print(f"10 s speed (tight Newton, dt {p.sim.dt:g}): tree {vt:.6f} m/s, bodies[{contact}] "
              f"{vb:.6f} m/s, rel. diff {100 * abs(vb - vt) / abs(vt):.3f} %", flush=True)


VARIANTS = {
    "bodies_generic_mod": ("bodies", {"contact": "generic"}),
    "bodies_generic_full": ("bodies", {"contact": "generic", "full_newton": True}),
    "bodies_cart_mod": ("bodies", {"contact": "cartesian"}),
    "bodies_cart_full": ("bodies", {"contact": "cartesian", "full_newton": True}),
    "bodies_generic_idx2": ("bodies", {"contact": "generic", "index2": True}),
    "bodies_generic_dense": ("bodies", {"contact": "generic", "sparse": False}),
    "bodies_generic_noreuse": ("bodies", {"contact": "generic", "reuse_mass": False}),
    "tree_mod": ("tree", {}),
    "tree_full": ("tree", {"full_newton": True}),
}


def timing(a) -> None:
    p = design(t_end=10.0)
    rows = []
    for name in a.variants:
        kind, kw = VARIANTS[name]
        res = []
        for _ in range(a.repeats):
            res.append(run_tree(p, **kw) if kind == "tree" else run_bodies(p, **kw))
        r = res[-1]
        wall = statistics.median(x["wall"] for x in res)
        cpu = statistics.median(x["cpu"] for x in res)
        rows.append((name, wall, cpu, r["newton"] / max(1, r["steps"]), r["jac"], r["steps"],
                     1e6 * cpu / max(1, r["steps"]), speed(r["traj"], p), r["ok"]))
        print(f"  {name}: {wall:.3f} s", file=sys.stderr, flush=True)
    print(f"{'variant':<24} {'wall[s]':>8} {'cpu[s]':>7} {'newton/step':>11} {'jac':>6}"
          f" {'steps':>6} {'us/step':>8} {'speed':>9}")
    for name, wall, cpu, nps, jac, steps, us, v, ok in rows:
        print(f"{name:<24} {wall:8.3f} {cpu:7.3f} {nps:11.2f} {jac:6d} {steps:6d} {us:8.1f}"
              f" {v:9.5f}{'' if ok else ' FAILED'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    v = sub.add_parser("validate")
    v.add_argument("--dts", type=float, nargs="*", default=[1e-3])
    v.add_argument("--t-short", type=float, default=0.5)
    v.add_argument("--contacts", nargs="*", default=["generic", "cartesian"])
    t = sub.add_parser("time")
    t.add_argument("--repeats", type=int, default=5)
    t.add_argument("--variants", nargs="*", default=list(VARIANTS))
    a = ap.parse_args(argv)
    validate(a) if a.cmd == "validate" else timing(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
