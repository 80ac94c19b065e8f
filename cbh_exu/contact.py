"""The report's ground-contact law (section 2.1.5, appendix C.2), as small pure functions.

One contact point at height z (ground at z = 0) and forward position x, with velocities vx, vz:

- **stance** if ``z < 0``, or ``z < stickynessVal`` while the point was already in stance
  (hysteresis that avoids chattering at lift-off);
- **normal force** (stance only) ``F_z = max(0, -k_z·z - d_z·vz)``: a spring-damper that only
  pushes;
- **stick**: a tangential spring-damper to an anchor point,
  ``F_x = -k_xy·(x - x_anchor) - d_xy·vx``; it switches to *slide* when ``|F_x| > μ_stick·F_z``;
- **slide**: Coulomb friction against the sliding velocity, ``F_x = -μ_slide·F_z·sign(vx)``;
  it switches back to *stick*, re-anchored where the point is, when ``μ_slide·F_z > d_xy·|vx|``.

The discrete state (stance flag, stick/slide mode, anchor) is frozen during every Newton solve;
the force law :func:`force` is a smooth-in-time function of the kinematics and that frozen state,
so Newton iterations see one consistent law. :func:`update_state` advances it once per accepted
step, ``s_{n+1} = update_state(end of step, s_n)``; ``sim.contact_update`` decides which state
the step itself is solved with (:mod:`cbh_exu.simulation.run`): ``"step"`` (default) solves step n+1
with ``s_n`` (a switch acts from the next step on), ``"event"`` re-solves a step whose end state
would switch the force law with ``update_state(end, s_n)`` until it is consistent (or a
chattering guard accepts it). Decisions where the report is silent:

- While airborne the anchor follows the point (it is set at every step end), so the touchdown step
  sticks to where the point was at the last airborne step end, and a new stance always starts in
  stick. Lift-off resets the mode (the report's isGC block resets the x-y block).
- In the plane the report's 2D magnitude/angle projection reduces to the component form above;
  the spatial robot's law in the ground plane (:func:`force_3d`, :func:`update_state_3d`,
  :class:`SpatialContactState`, below) keeps it 2-D and reduces to this one for y = v_y = 0.
- At most one stick/slide transition per step, checked on the state at the step's end (from
  the step's start state s_n, also in the ``"event"`` re-solves).
- The sliding direction sign(vx) is part of the discrete state: taken at each step end and held
  during the next step. A sliding point whose velocity reverses inside a step passes |vx| below
  μ_slide·F_z/d_xy on the way and sticks at the next step end; freezing the sign keeps Coulomb's
  discontinuity out of the Newton iterations (where it stalls convergence).

Forces are per foot corner; a contact point that carries ``n`` corners multiplies them by ``n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .params import Contact


@dataclass(frozen=True)
class ContactState:
    """Discrete state of one contact point, held constant during a time step."""

    stance: bool = False
    sliding: bool = False
    anchor_x: float = 0.0  # stick spring's anchor (forward position) [m]
    slide_dir: float = 0.0  # sign of the sliding velocity, frozen for the step (+1, -1 or 0)

    @property
    def code(self) -> int:
        """0 = air, 1 = stick, 2 = slide (for trajectories and FMU outputs)."""
        return 0 if not self.stance else (2 if self.sliding else 1)



@dataclass
class ContactPoint:
    """A contact point of a robot's foot: where it sits on the plate's underside (local x [m]
    from the plate's middle, forward), how many foot corners it carries, and its discrete state
    (advanced once per step by the robot's contact update)."""

    local_x: float
    corners: int
    state: ContactState = field(default_factory=ContactState)

def in_stance(z: float, state: ContactState, p: Contact) -> bool:
    """The report's stance condition with the stickiness hysteresis."""
    return z < 0.0 or (state.stance and z < p.stickyness)


def normal_force(z: float, vz: float, p: Contact) -> float:
    """F_z = -k_z·z - d_z·vz, limited to pushing (>= 0) [N, per corner]."""
    fz = -p.k_z * z - p.d_z * vz
    return fz if fz > 0.0 else 0.0


def force(x: float, z: float, vx: float, vz: float, state: ContactState,
          p: Contact) -> tuple[float, float]:
    """Tangential and normal force (F_x, F_z) [N, per corner] for the frozen state of this step."""
    if not in_stance(z, state, p):
        return 0.0, 0.0
    fz = normal_force(z, vz, p)
    if state.sliding:
        return -p.mu_slide * fz * state.slide_dir, fz
    return -p.k_xy * (x - state.anchor_x) - p.d_xy * vx, fz


def update_state(x: float, z: float, vx: float, vz: float, state: ContactState,
                 p: Contact) -> ContactState:
    """Advance the state machine once: the state after a step ending at (x, z, vx, vz) that
    started in ``state`` (applied after the accepted step; with ``sim.contact_update=event`` also
    evaluated on each converged solve of a step, to decide a re-solve)."""
    if not in_stance(z, state, p):
        return ContactState(stance=False, sliding=False, anchor_x=x)
    fz = normal_force(z, vz, p)
    if not state.sliding:
        ft = -p.k_xy * (x - state.anchor_x) - p.d_xy * vx
        if abs(ft) > p.mu_stick * fz:
            return ContactState(True, True, state.anchor_x, _sign(vx))
        return ContactState(True, False, state.anchor_x)
    if p.mu_slide * fz > p.d_xy * abs(vx):
        return ContactState(True, False, x)
    return ContactState(True, True, state.anchor_x, _sign(vx))


def _sign(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def stick_state(x: float, z: float, vx: float, vz: float) -> ContactState:
    """A point in stance and stick, anchored where it is (the static start's states)."""
    return ContactState(True, False, x)


def height(x: float, z: float, vx: float, vz: float) -> float:
    """The point's height z [m] above the ground from its kinematics."""
    return z


def stick_force_limit(fz: float, p: Contact) -> float:
    """|F_t| above which a sticking point starts to slide: μ_stick·F_z [N]."""
    return p.mu_stick * fz


def slide_release_speed(fz: float, p: Contact) -> float:
    """Speed below which a sliding point sticks again: μ_slide·F_z/d_xy [m/s]."""
    return math.inf if p.d_xy == 0.0 else p.mu_slide * fz / p.d_xy


# ------------------------------------------------------------------------------------------------
# the law in the ground plane (the spatial robot: x forward, y lateral, z up)
#
# Section 2.1.5 as the report states it: the stick spring-damper acts on the 2-D deflection from
# the anchor and the 2-D velocity, each projected on its own direction, which is the component
# form -k_xy·(d_x, d_y) - d_xy·(v_x, v_y); slide when |F_t| > μ_stick·F_z; sliding friction
# μ_slide·F_z opposite the 2-D sliding *velocity vector*; stick again (re-anchored where the point
# is) when μ_slide·F_z > d_xy·|v|. The hysteresis, the stance test and the once-per-step state
# update are those of the planar law above; the frozen slide direction is the unit vector of the
# velocity at the step end (the planar sign(vx) is its 1-D case). With y = v_y = 0 and the anchor's
# y equal to the point's, every force and every decision is the planar law's, bitwise: a hypot
# with a zero argument is the other argument's magnitude and vx/|vx| is ±1 exactly.


@dataclass(frozen=True)
class SpatialContactState:
    """Discrete state of one contact point of the spatial law, held constant during a step.

    The same fields as :class:`ContactState` with a 2-D anchor and a 2-D frozen slide direction
    (``slide_dir``: a unit vector (u_x, u_y) or (0, 0)), so that a contact-update policy reads
    both laws alike (:func:`cbh_exu.contact_update.state_key`).
    """

    stance: bool = False
    sliding: bool = False
    anchor_x: float = 0.0  # stick spring's anchor, forward position [m]
    anchor_y: float = 0.0  # stick spring's anchor, lateral position [m]
    slide_dir: tuple[float, float] = (0.0, 0.0)  # unit sliding direction, frozen for the step

    @property
    def code(self) -> int:
        """0 = air, 1 = stick, 2 = slide (for trajectories and FMU outputs)."""
        return 0 if not self.stance else (2 if self.sliding else 1)


def force_3d(x: float, y: float, z: float, vx: float, vy: float, vz: float,
             state: SpatialContactState, p: Contact) -> tuple[float, float, float]:
    """(F_x, F_y, F_z) [N, per corner] of one point for the frozen state of this step."""
    if not in_stance(z, state, p):
        return 0.0, 0.0, 0.0
    fz = normal_force(z, vz, p)
    if state.sliding:
        ux, uy = state.slide_dir
        return -p.mu_slide * fz * ux, -p.mu_slide * fz * uy, fz
    return (-p.k_xy * (x - state.anchor_x) - p.d_xy * vx,
            -p.k_xy * (y - state.anchor_y) - p.d_xy * vy, fz)


def update_state_3d(x: float, y: float, z: float, vx: float, vy: float, vz: float,
                    state: SpatialContactState, p: Contact) -> SpatialContactState:
    """:func:`update_state` in the ground plane: the state after a step ending at the point's
    (x, y, z) and (vx, vy, vz) that started in ``state``."""
    if not in_stance(z, state, p):
        return SpatialContactState(stance=False, sliding=False, anchor_x=x, anchor_y=y)
    fz = normal_force(z, vz, p)
    if not state.sliding:
        ftx = -p.k_xy * (x - state.anchor_x) - p.d_xy * vx
        fty = -p.k_xy * (y - state.anchor_y) - p.d_xy * vy
        if math.hypot(ftx, fty) > p.mu_stick * fz:
            return SpatialContactState(True, True, state.anchor_x, state.anchor_y,
                                       _direction(vx, vy))
        return SpatialContactState(True, False, state.anchor_x, state.anchor_y)
    if p.mu_slide * fz > p.d_xy * math.hypot(vx, vy):
        return SpatialContactState(True, False, x, y)
    return SpatialContactState(True, True, state.anchor_x, state.anchor_y, _direction(vx, vy))


def stick_state_3d(x: float, y: float, z: float, vx: float, vy: float, vz: float
                   ) -> SpatialContactState:
    """A point in stance and stick, anchored where it is in the ground plane (a static start)."""
    return SpatialContactState(True, False, x, y)


def height_3d(x: float, y: float, z: float, vx: float, vy: float, vz: float) -> float:
    """The point's height z [m] above the ground from its kinematics."""
    return z


def _direction(vx: float, vy: float) -> tuple[float, float]:
    """The unit vector of (vx, vy), (0, 0) for a point at rest."""
    speed = math.hypot(vx, vy)
    return (vx / speed, vy / speed) if speed > 0.0 else (0.0, 0.0)


class SpatialLaw:
    """The spatial law as a contact-update policy calls it (:mod:`cbh_exu.contact_update`):
    ``force(*kinematics, state, p)`` and ``update_state(*kinematics, state, p)`` with the point's
    kinematics ``(x, y, z, vx, vy, vz)``, and as the static start calls it
    (:mod:`cbh_exu.simulation.start`): ``stick_state(*kinematics)``, ``height(*kinematics)``;
    this module itself is the planar law's (``(x, z, vx, vz)``)."""

    force = staticmethod(force_3d)
    update_state = staticmethod(update_state_3d)
    stick_state = staticmethod(stick_state_3d)
    height = staticmethod(height_3d)
