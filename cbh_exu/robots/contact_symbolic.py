"""The report's ground-contact law as Exudyn symbolic user functions (evaluated in C++).

``contact.backend = "symbolic"`` replaces the kinematic tree's Python ``forceUserFunction`` by one
``ObjectConnectorCartesianSpringDamper`` per contact point, between a ground marker at the origin
and a ``MarkerKinematicTreeRigid`` on the foot link at the point's local x. Its
``springForceUserFunction`` is a symbolic expression (``exudyn.symbolic``) of the point's position
and velocity (the connector passes them as ``displacement``/``velocity``: marker 1 minus the ground
marker at the origin, with zero offset) and of four named symbolic variables per point that carry
the frozen discrete state of :class:`cbh_exu.contact.ContactState`: ``stance``, ``sliding``,
``anchor_x`` and ``slide_dir``. The once-per-step post-step function
(``update_contact_states`` of the robot) sets them from the same ``ContactState`` objects the Python
path uses, via :meth:`set_states`.

The expression is :func:`cbh_exu.contact.force` operation for operation (same products and sums in
the same order), so the force matches the Python reference to round-off; the point kinematics come
from the robot's foot marker (``robot.foot_marker``: the tree's link frame, or the foot body of
:class:`cbh_exu.robots.chain_bodies.BodyChainRobot`) instead of ``points_kinematics``, which differs
in round-off only.
The stance test ``z < 0 or (stance and z < stickyness)`` is written ``z < stance·stickyness``,
identical for ``stickyness >= 0`` (validated). The connector returns the negated contact force
(Exudyn adds ``+J₁ᵀ·f`` to the left-hand side of marker 1's body, i.e. ``-f`` acts on it).

Why connectors and not a symbolic ``forceUserFunction`` on the tree itself: that user function
receives ``q``/``q_t`` as named symbolic vectors, and in Exudyn 1.13.6 a named symbolic vector of 8
or more entries corrupts the heap (``free(): invalid pointer`` / segfault; the chain has 20-odd
coordinates). The connector's arguments are 3-vectors.

The symbolic user function objects and the variables are kept alive in this object (Exudyn holds
only raw pointers to the expression trees).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii

if TYPE_CHECKING:
    from ..contact import ContactState
    from .protocol import HopperModel

esym = exu.symbolic

_ARG_TYPES = ["MainSystem", "Real", "Index", "StdVector3D", "StdVector3D", "StdVector3D",
              "StdVector3D", "StdVector3D"]
_ARG_NAMES = ["mbs", "t", "itemNumber", "displacement", "velocity", "stiffness", "damping",
              "offset"]


class _PointVariables:
    """Named symbolic variables holding one contact point's frozen state, with a change cache."""

    __slots__ = ("stance", "sliding", "anchor_x", "slide_dir", "_last")

    def __init__(self, j: int):
        self.stance = esym.Real(f"stance{j}", 0.0)
        self.sliding = esym.Real(f"sliding{j}", 0.0)
        self.anchor_x = esym.Real(f"anchor_x{j}", 0.0)
        self.slide_dir = esym.Real(f"slide_dir{j}", 0.0)
        self._last: tuple[float, float, float, float] | None = None

    def set(self, st: ContactState) -> None:
        new = (1.0 if st.stance else 0.0, 1.0 if st.sliding else 0.0, st.anchor_x, st.slide_dir)
        last = self._last
        if last is None:
            last = (None, None, None, None)
        if new[0] != last[0]:
            self.stance.SetValue(new[0])
        if new[1] != last[1]:
            self.sliding.SetValue(new[1])
        if new[2] != last[2]:
            self.anchor_x.SetValue(new[2])
        if new[3] != last[3]:
            self.slide_dir.SetValue(new[3])
        self._last = new


class SymbolicContact:
    """C++-evaluated contact forces of a robot's foot (tree, bodies or ANCF; see module doc)."""

    def __init__(self, robot: HopperModel):
        mbs = robot.mbs
        pc = robot.p.contact
        self.ground = mbs.AddObject(eii.ObjectGround(visualization=eii.VObjectGround(show=False)))
        self.ground_marker = mbs.AddMarker(eii.MarkerBodyPosition(
            bodyNumber=self.ground, localPosition=[0.0, 0.0, 0.0],
            visualization=eii.VMarkerBodyPosition(show=False)))
        self.variables: list[_PointVariables] = []
        self.functions: list = []  # symbolic user functions: must outlive the connectors
        self._keep: list = []  # argument/return expressions referenced by the functions
        self.markers = []
        self.connectors = []
        for j, pt in enumerate(robot.points):
            var = _PointVariables(j)
            marker = robot.foot_marker(pt.local_x)  # tree link or foot body, at the point
            connector = mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
                markerNumbers=[self.ground_marker, marker],
                stiffness=[0.0, 0.0, 0.0], damping=[0.0, 0.0, 0.0], offset=[0.0, 0.0, 0.0],
                visualization=eii.VObjectConnectorCartesianSpringDamper(show=False)))
            fn = self._make_function(mbs, connector, var, pt.corners, pc)
            mbs.SetObjectParameter(connector, "springForceUserFunction", fn)
            self.variables.append(var)
            self.functions.append(fn)
            self.markers.append(marker)
            self.connectors.append(connector)

    def _make_function(self, mbs: exu.MainSystem, connector, var: _PointVariables, corners: int,
                       pc):
        rec = esym.GetRecording()
        esym.SetRecording(True)
        try:
            args = [mbs, esym.Real("t", 0.0), esym.Real("itemNumber", 0)]
            args += [esym.Vector(name, [0.0, 0.0, 0.0]) for name in _ARG_NAMES[3:]]
            pos, vel = args[3], args[4]
            x, z, vx, vz = pos[0], pos[1], vel[0], vel[1]
            zero = esym.Real(0.0)
            # cl.normal_force: fz = -k_z*z - d_z*vz, limited to >= 0
            fz_raw = esym.Real(-pc.k_z) * z - esym.Real(pc.d_z) * vz
            fz = esym.IfThenElse(fz_raw > zero, fz_raw, zero)
            # cl.force: slide -mu_slide*fz*dir, stick -k_xy*(x - anchor) - d_xy*vx
            f_slide = esym.Real(-pc.mu_slide) * fz * var.slide_dir
            f_stick = esym.Real(-pc.k_xy) * (x - var.anchor_x) - esym.Real(pc.d_xy) * vx
            fx = esym.IfThenElse(var.sliding, f_slide, f_stick)
            # cl.in_stance: z < 0 or (stance and z < stickyness)  <=>  z < stance*stickyness
            stance = z < var.stance * esym.Real(pc.stickyness)
            n = esym.Real(float(corners))
            # the connector adds +f to marker 1's left-hand side: return minus the contact force
            ret = esym.Vector([esym.IfThenElse(stance, -(n * fx), zero),
                               esym.IfThenElse(stance, -(n * fz), zero), zero])
        finally:
            esym.SetRecording(rec)
        fn_dict = {"functionName": "contactForce", "argList": args, "argTypeList": _ARG_TYPES,
                   "returnValue": ret, "returnType": "StdVector3D"}
        fn = esym.UserFunction()
        fn.SetUserFunctionFromDict(mbs, fn_dict, "springForceUserFunction", connector, "None")
        self._keep.append((args, ret, fz, fx, stance))
        return fn

    def set_states(self, points) -> None:
        """Copy every point's frozen :class:`ContactState` into the symbolic variables."""
        for var, pt in zip(self.variables, points, strict=True):
            var.set(pt.state)


# ------------------------------------------------------------------------------------------------
# the spatial robot's four corners (cbh_exu.robots.spatial): the law in the ground plane


class _CornerVariables:
    """Named symbolic variables holding one corner's frozen
    :class:`cbh_exu.contact.SpatialContactState`, with a change cache."""

    __slots__ = ("stance", "sliding", "anchor_x", "anchor_y", "slide_x", "slide_y", "_last")

    def __init__(self, j: int):
        self.stance = esym.Real(f"stance{j}", 0.0)
        self.sliding = esym.Real(f"sliding{j}", 0.0)
        self.anchor_x = esym.Real(f"anchor_x{j}", 0.0)
        self.anchor_y = esym.Real(f"anchor_y{j}", 0.0)
        self.slide_x = esym.Real(f"slide_x{j}", 0.0)
        self.slide_y = esym.Real(f"slide_y{j}", 0.0)
        self._last: tuple | None = None

    def set(self, st) -> None:
        new = (1.0 if st.stance else 0.0, 1.0 if st.sliding else 0.0, st.anchor_x, st.anchor_y,
               st.slide_dir[0], st.slide_dir[1])
        last = self._last or (None,) * 6
        for var, value, old in zip((self.stance, self.sliding, self.anchor_x, self.anchor_y,
                                    self.slide_x, self.slide_y), new, last, strict=True):
            if value != old:
                var.SetValue(value)
        self._last = new


class SpatialSymbolicContact:
    """C++-evaluated contact forces of the spatial robot's four foot corners: one
    ``ObjectConnectorCartesianSpringDamper`` per corner between a ground marker at the origin and
    a position marker on the foot body at the corner (``robot.foot_marker(x, y)``), its
    ``springForceUserFunction`` the expression of :func:`cbh_exu.contact.force_3d` operation for
    operation, the frozen state in six named variables per corner (stance, sliding, the 2-D
    anchor and slide direction) set by :meth:`set_states`.

    The connector's displacement and velocity are the corner's in Exudyn's axes (X forward, Y up,
    Z = −y); the law is written in the report's (x = X, y = −Z, z = Y); the returned vector is
    minus the contact force in Exudyn's axes (as :class:`SymbolicContact`).
    """

    def __init__(self, robot):
        mbs = robot.mbs
        pc = robot.p.contact
        self.ground = mbs.AddObject(eii.ObjectGround(visualization=eii.VObjectGround(show=False)))
        self.ground_marker = mbs.AddMarker(eii.MarkerBodyPosition(
            bodyNumber=self.ground, localPosition=[0.0, 0.0, 0.0],
            visualization=eii.VMarkerBodyPosition(show=False)))
        self.variables: list[_CornerVariables] = []
        self.functions: list = []  # symbolic user functions: must outlive the connectors
        self._keep: list = []
        self.markers = []
        self.connectors = []
        for j, pt in enumerate(robot.points):
            var = _CornerVariables(j)
            marker = robot.foot_marker(pt.local_x, pt.local_y)
            connector = mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
                markerNumbers=[self.ground_marker, marker],
                stiffness=[0.0, 0.0, 0.0], damping=[0.0, 0.0, 0.0], offset=[0.0, 0.0, 0.0],
                visualization=eii.VObjectConnectorCartesianSpringDamper(show=False)))
            fn = self._make_function(mbs, connector, var, pc)
            mbs.SetObjectParameter(connector, "springForceUserFunction", fn)
            self.variables.append(var)
            self.functions.append(fn)
            self.markers.append(marker)
            self.connectors.append(connector)

    def _make_function(self, mbs, connector, var: _CornerVariables, pc):
        rec = esym.GetRecording()
        esym.SetRecording(True)
        try:
            args = [mbs, esym.Real("t", 0.0), esym.Real("itemNumber", 0)]
            args += [esym.Vector(name, [0.0, 0.0, 0.0]) for name in _ARG_NAMES[3:]]
            pos, vel = args[3], args[4]
            x, y, z = pos[0], -pos[2], pos[1]
            vx, vy, vz = vel[0], -vel[2], vel[1]
            zero = esym.Real(0.0)
            # cl.normal_force
            fz_raw = esym.Real(-pc.k_z) * z - esym.Real(pc.d_z) * vz
            fz = esym.IfThenElse(fz_raw > zero, fz_raw, zero)
            # cl.force_3d: slide -mu_slide*fz*u, stick -k_xy*(r - anchor) - d_xy*v
            nmu = esym.Real(-pc.mu_slide)
            fx = esym.IfThenElse(var.sliding, nmu * fz * var.slide_x,
                                 esym.Real(-pc.k_xy) * (x - var.anchor_x)
                                 - esym.Real(pc.d_xy) * vx)
            fy = esym.IfThenElse(var.sliding, nmu * fz * var.slide_y,
                                 esym.Real(-pc.k_xy) * (y - var.anchor_y)
                                 - esym.Real(pc.d_xy) * vy)
            stance = z < var.stance * esym.Real(pc.stickyness)
            # minus the force in Exudyn's axes: -(fx, fz, -fy)
            ret = esym.Vector([esym.IfThenElse(stance, -fx, zero),
                               esym.IfThenElse(stance, -fz, zero),
                               esym.IfThenElse(stance, fy, zero)])
        finally:
            esym.SetRecording(rec)
        fn_dict = {"functionName": "contactForce3D", "argList": args, "argTypeList": _ARG_TYPES,
                   "returnValue": ret, "returnType": "StdVector3D"}
        fn = esym.UserFunction()
        fn.SetUserFunctionFromDict(mbs, fn_dict, "springForceUserFunction", connector, "None")
        self._keep.append((args, ret, fz, fx, fy, stance))
        return fn

    def set_states(self, points) -> None:
        """Copy every corner's frozen state into the symbolic variables."""
        for var, pt in zip(self.variables, points, strict=True):
            var.set(pt.state)
