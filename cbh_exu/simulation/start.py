"""Where a run starts: the robot's state at t = 0 and the rotor's spin-up (group ``start``).

Two starts (``start.kind``, :class:`cbh_exu.params.Start`):

- ``"stress_free"`` (the report's, the default): the robot as built, i.e. the undeformed shape at
  rest with the foot plate touching z = 0 and its contact points airborne, the rotor at
  ``head.initial_speed``. Nothing here touches it: the system is bitwise that of the builder.
  This shape is not at rest under gravity (Table 4.1: its head is several centimetres above
  the static equilibrium, bench/RESULTS.md, section "The converged model (issue 17)"), so every
  run starts with a fall onto the ground and into the beam.
- ``"static"``: the robot placed in static equilibrium on the ground. :func:`static_equilibrium`
  solves it with Exudyn's static solver (``mbs.SolveStatic``, full Newton) on a twin of the
  robot (same parameters; a planar robot's twin has its coordinates too) with gravity on,
  every foot contact point in stance
  and stick with its anchor at its initial position (the stick springs hold the foot's x, and
  for the spatial robot its four corners' 2-D anchors hold x, y and the yaw; the equilibrium has
  no horizontal load, so they carry ~1e-5 N), the rotor command 0 and the rotor held at
  ``head.initial_angle`` relative to the head
  (:meth:`~cbh_exu.robots.protocol.HopperModel.hold_rotor`: a coordinate constraint in the plane,
  a stiff motor spring on the spatial robot; the rotor is at rest where it was put, its weight's
  moment carried by the hold). The contact law's own helpers (the robot's ``contact_law``, the
  planar law :mod:`cbh_exu.contact` or :class:`cbh_exu.contact.SpatialLaw`) give each point's
  stick state and height, so one solve serves both robots; the spatial robot is solved on a twin
  of its own parametrization (:meth:`cbh_exu.robots.spatial.SpatialChainRobot.static_twin`,
  mapped back by its ``static_placement``). :func:`place` copies the solution into the
  simulated system as its initial (and current) coordinates, every velocity zero, and returns
  the contact states of the static solve (stick, anchored where the solve held the corners),
  which the contact update starts from. At t = 0 the hold is gone: the rotor's weight moment
  (at most m_rot·g·c_rot, c_rot its centre of mass's radius) is then carried by the speed
  controller, which lets the rotor creep at ω_rel = moment/k_ctrl until the spin-up takes over;
  the head feels the same moment through the controller as through the hold, so the rest of
  the robot stays at rest (``tests/sim/test_start.py``; a rotor hanging below its axis does not
  creep at all).

The spin-up (``start.spin_up_time`` = T > 0, any kind): the rotor command ω_des(t) =
ω·s(t/T) with the C¹ smoothstep s(u) = 3u² − 2u³ (s(0) = 0, s(1) = 1, zero slope at both ends:
the commanded rotor acceleration starts and ends at zero instead of jumping, and its largest
value is 1.5·ω/T), then ω. Why a ramp at all: the rotor controller's time constant
J/k_ctrl (Table 2.4: 0.44 ms) is shorter than the default 1 ms step, so a step command
overshoots in the first step and rings for several steps (figures: bench/RESULTS.md); with the
ramp the command moves by at most 1.5·ω·dt/T per step and the rotor follows it within
~J/k_ctrl·dω/dt. :class:`SpinUp` sets
the command once per accepted step, for the end time of the next step (the implicit integrator
evaluates the controller torque at the step's end), through ``robot.set_omega_command``; it is
a step callback of the simulation (:meth:`cbh_exu.simulation.Simulation.add_step_callback`) and
stops touching the system once the ramp has ended (a changed item parameter refreshes the
modified-Newton Jacobian). T = 0 installs nothing: the run is bitwise the report's step command.
A command given while the ramp lasts (the FMU's ``omega_command``) is ramped the same way.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import exudyn as exu
import numpy as np

from .. import contact as cl
from ..params import HopperParams, start_warnings
from ..robots.registry import build_robot

if TYPE_CHECKING:
    from ..robots.protocol import HopperModel

log = logging.getLogger(__name__)

#: [-] relative Newton tolerance of the static solve (the residual against the loads' scale)
STATIC_REL_TOL = 1e-10
#: [N] absolute Newton residual tolerance of the static solve, per newton of the robot's weight
STATIC_ABS_TOL_PER_WEIGHT = 1e-10
#: Newton iterations of the static solve at most
STATIC_MAX_ITER = 50
#: [-] the smallest load step Exudyn's adaptive static solver may take. Its default (1e-8) lets a
#: design without an equilibrium (a limit point of the load: a robot that tips or snaps through)
#: creep towards it in ever smaller steps for minutes (a search trial of the default box: > 2 min,
#: never ending); at 1e-3 the same design fails in 0.2 s, and a design that has an equilibrium
#: reaches it as before (tests/test_start.py)
STATIC_MIN_STEP = 1e-3
#: static solves at most: a contact point that the solution lifts off the ground is made airborne
#: and the equilibrium solved again (a robot that tips onto one edge)
STATIC_MAX_PASSES = 3


def smoothstep(u: float) -> float:
    """The C¹ ramp s(u) = 3u² − 2u³ on [0, 1] (0 below, 1 above): s(0) = 0, s(1) = 1,
    s'(0) = s'(1) = 0."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


def spin_up_factor(t: float, spin_up_time: float) -> float:
    """The share s(t/T) [-] of the rotor command at time ``t`` [s] for a spin-up of ``spin_up_time``
    T [s] (1 for T = 0: the step command)."""
    if spin_up_time <= 0.0:
        return 1.0
    return smoothstep(t / spin_up_time)


@dataclass(frozen=True)
class StaticStart:
    """The static equilibrium of a robot on the ground (:func:`static_equilibrium`)."""

    q: np.ndarray  # ODE2 coordinates [m, rad, -] of the robot's layout (velocities are zero)
    #: contact states the equilibrium holds (stick or airborne; the spatial robot's
    #: :class:`~cbh_exu.contact.SpatialContactState`)
    states: list[cl.ContactState | cl.SpatialContactState]
    newton_iterations: int  # of the static solves, summed
    passes: int  # static solves (> 1: a contact point lifted off and was made airborne)

    def contact_forces(self, robot: HopperModel) -> list[tuple[float, ...]]:
        """The force [N] of every contact point of ``robot`` (built from the same parameters;
        all the corners it carries) at the equilibrium, with its states, as the robot's contact
        law gives it: (F_x, F_z) in the plane, (F_x, F_y, F_z) for the spatial robot."""
        law = getattr(robot, "contact_law", cl)
        pc = robot.p.contact
        return [tuple(pt.corners * f for f in law.force(*k, st, pc)) for (pt, *k), st in
                zip(robot.points_kinematics(self.q, np.zeros_like(self.q)), self.states,
                    strict=True)]


class StaticStartError(RuntimeError):
    """The static solver found no equilibrium of the robot on the ground (one line)."""


def _static_settings(weight: float) -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    st = ss.staticSolver
    st.numberOfLoadSteps = 1  # the tree's gravity and the contact are not load-scaled: one step
    st.adaptiveStep = True
    st.minimumStepSize = STATIC_MIN_STEP
    st.newton.useModifiedNewton = False
    st.newton.relativeTolerance = STATIC_REL_TOL
    st.newton.absoluteTolerance = STATIC_ABS_TOL_PER_WEIGHT * max(weight, 1.0)
    st.newton.maxIterations = STATIC_MAX_ITER
    st.verboseMode = 0
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.show.computationTime = False
    ss.show.statistics = False
    return ss


def _set_states(robot: HopperModel, states: list) -> None:
    for pt, st in zip(robot.points, states, strict=True):
        pt.state = st
    sym = getattr(robot, "symbolic_contact", None)
    if sym is not None:
        sym.set_states(robot.points)


def static_equilibrium(p: HopperParams, target: HopperModel | None = None) -> StaticStart:
    """The static equilibrium of the robot of ``p`` standing on the ground (module doc).

    Solved on a twin of the robot (``build_robot(p, static=True)``; the spatial robot's has its
    own parametrization, mapped onto ``target``, the robot of ``p`` the run steps (built here
    when None), by its ``static_placement``, which also applies ``robot.initial_yaw`` and
    ``initial_roll``): its rotor command set to 0 (no controller torque at rest) and
    its rotor held at ``head.initial_angle`` relative to the head; every contact point in stance
    and stick, anchored where it is in the stress-free shape (the planar law's x, the spatial
    law's x and y: ``contact_law.stick_state``). Newton starts from the stress-free
    shape sunk by the linear sinkage m·g/(4·k_z), where the normal springs already push (at
    z = 0 the contact law has its kink and no stiffness). A point that ends above the ground
    (z >= 0: no normal force) is made airborne and the equilibrium solved again.
    Raises :class:`StaticStartError` when Newton fails or the equilibrium needs more friction
    than stick allows (|F_t| > μ_stick·F_z at a point, F_t the tangential force in the ground
    plane).
    """
    twin = build_robot(p, static=True)
    law = getattr(twin, "contact_law", cl)
    twin.set_omega_command(0.0)
    twin.hold_rotor()
    mbs = twin.mbs
    mbs.Assemble()
    sd = mbs.systemData
    q = np.array(sd.GetODE2Coordinates())
    zero = np.zeros_like(q)
    weight = twin.total_mass() * p.sim.gravity_g
    states = [law.stick_state(*k) for _, *k in twin.points_kinematics(q, zero)]
    if p.contact.k_z > 0:  # (k_z = 0 is refused unless physical=False)
        # the foot's linear sinkage (q[1] is the foot's height in every robot): the springs push
        q[1] -= weight / (4.0 * p.contact.k_z)
    iterations = passes = 0
    for _ in range(STATIC_MAX_PASSES):
        passes += 1
        _set_states(twin, states)
        sd.SetODE2Coordinates(list(q), configuration=exu.ConfigurationType.Initial)
        solver = exu.MainSolverStatic()
        try:
            ok = bool(solver.SolveSystem(mbs, _static_settings(weight)))
        except Exception as exc:  # noqa: BLE001 -- reported as the start's failure
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            raise StaticStartError("start.kind=static: Exudyn's static solver failed: "
                                   + (lines[0] if lines else repr(exc))) from None
        iterations += int(getattr(solver.it, "newtonStepsCount", 0))
        if not ok:
            raise StaticStartError("start.kind=static: Exudyn's static solver found no"
                                   " equilibrium of the robot on the ground")
        q = np.array(sd.GetODE2Coordinates())
        lifted = [j for j, (_, *k) in enumerate(twin.points_kinematics(q, zero))
                  if states[j].stance and law.height(*k) >= 0.0]
        if not lifted:
            break
        states = [replace(st, stance=False, sliding=False) if j in lifted else st
                  for j, st in enumerate(states)]
    else:
        raise StaticStartError(f"start.kind=static: no equilibrium with the contact points"
                               f" that carry it after {STATIC_MAX_PASSES} static solves")
    if not all(st.stance for st in states):
        raise StaticStartError("start.kind=static: the robot does not stand on its foot (a"
                               " contact point lifts off in the static equilibrium)")
    mu = p.contact.mu_stick
    for j, f in enumerate(StaticStart(q, states, 0, 0).contact_forces(twin)):
        ft, fz = math.hypot(*f[:-1]), f[-1]
        if ft > mu * fz:
            raise StaticStartError(f"start.kind=static: contact point {j} needs |F_t| ="
                                   f" {ft:.3g} N > mu_stick*F_z = {mu * fz:.3g} N to stand:"
                                   " the robot slides, it has no static equilibrium in stick")
    log.debug("static start: %d Newton iterations in %d pass(es), foot height = %.4g m",
              iterations, passes, q[1])
    q, states = twin.static_placement(q, states, build_robot(p) if target is None else target)
    return StaticStart(q, states, iterations, passes)


#: the start warnings this process has logged (each once)
_WARNED: set[str] = set()


def place(robot: HopperModel, p: HopperParams) -> list | None:
    """Put the assembled ``robot`` (built from ``p``) into the state ``p.start`` asks for.

    ``"stress_free"``: nothing to do (the builder's state), returns None. ``"static"``: the
    coordinates of :func:`static_equilibrium` become the system's initial and current
    coordinates (velocities stay zero: a static start has ``head.initial_speed`` = 0); returns
    the contact states the run starts from. Logs :func:`cbh_exu.params.start_warnings`.
    """
    for msg in start_warnings(p):
        if msg not in _WARNED:  # once per process: a study's runs share their settings
            _WARNED.add(msg)
            log.warning("%s", msg)
    if p.start.kind != "static":
        return None
    st = static_equilibrium(p, robot)
    sd = robot.mbs.systemData
    if len(sd.GetODE2Coordinates()) != len(st.q):
        raise StaticStartError(f"start.kind=static: the robot has {len(sd.GetODE2Coordinates())}"
                               f" coordinates, its static twin {len(st.q)}")
    for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
        sd.SetODE2Coordinates(list(st.q), configuration=cfg)
    return list(st.states)


class SpinUp:
    """The rotor command's spin-up (module doc): a step callback that sets ω_des = ω·s(t/T) for
    the end of the next step, until the ramp has ended.

    ``robot``: the robot whose ``set_omega_command`` it drives; ``omega`` [rad/s] the command to
    reach (magnitude); ``spin_up_time`` T [s] > 0; ``dt`` [s] the nominal step. Construction sets
    the command of the first step (ω·s(dt/T)).
    """

    def __init__(self, robot: HopperModel, omega: float, spin_up_time: float, dt: float):
        if not spin_up_time > 0:
            raise ValueError(f"a spin-up needs start.spin_up_time > 0 s (got {spin_up_time!r})")
        self.robot = robot
        self.omega = float(omega)
        self.spin_up_time = float(spin_up_time)
        self.dt = float(dt)
        self.done = False
        self._apply(self.dt)

    def _apply(self, t_next: float) -> None:
        share = spin_up_factor(t_next, self.spin_up_time)
        self.robot.set_omega_command(self.omega * share)
        if share >= 1.0:
            self.done = True

    def __call__(self, t: float, q: np.ndarray, qt: np.ndarray) -> bool:
        """Step callback: the step to ``t`` is accepted; set the command for ``t + dt``."""
        if not self.done:
            self._apply(t + self.dt)
        return True

    def restart(self, t: float) -> None:
        """The run restarts at ``t`` [s] (a checkpoint of the FMU): the command of the next
        step is the ramp's at ``t + dt`` (the target once the ramp has ended)."""
        self.done = False
        self._apply(t + self.dt)

    def set_command(self, omega: float, t: float) -> None:
        """A new command ``omega`` [rad/s] to reach, from the step after ``t`` [s] on (ramped
        while the spin-up lasts, else applied as is)."""
        self.omega = float(omega)
        if self.done:
            self.robot.set_omega_command(self.omega)
        else:
            self._apply(t + self.dt)


def spin_up(robot: HopperModel, p: HopperParams) -> SpinUp | None:
    """The :class:`SpinUp` of ``p`` (``start.spin_up_time`` > 0) for ``robot``, else None."""
    if p.start.spin_up_time > 0 and math.isfinite(p.start.spin_up_time):
        return SpinUp(robot, p.design.omega, p.start.spin_up_time, p.sim.dt)
    return None
