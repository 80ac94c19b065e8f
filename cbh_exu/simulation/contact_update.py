"""Where the contact's discrete state advances: the contact-update policies of a simulation.

The contact law (:mod:`cbh_exu.contact`) has a discrete state per contact point (air / stick /
slide, the stick anchor, the slide direction) that is constant during every Newton solve. A
:class:`ContactUpdate` decides when it changes; :class:`cbh_exu.simulation.run.Simulation` calls it
from Exudyn's user functions and owns nothing of it. ``sim.contact_update`` chooses the policy
(:func:`policy_for`; ``"auto"`` is ``"event"`` for every beam kind,
:attr:`cbh_exu.params.HopperParams.contact_update_mode`):

- :class:`StepUpdate` (``"step"``): after every accepted step, ``s_{n+1} = update_state(end of
  step n+1, s_n)``. The step that crosses a switching condition (touchdown, lift-off, stick/slide,
  slide direction) is solved with the old state; the new one acts from the next step on (a lag of
  one step: several % of forward speed at dt >= 1 ms, bench/RESULTS.md).
- :class:`EventUpdate` (``"event"``): event-consistent steps (every beam kind: the foot is
  ``q[0:3]`` in each robot). Every attempt of a step (also after a step reduction) starts from
  the step's start state ``s_n``. After each converged Newton solve it evaluates
  ``s' = update_state(end, s_n)``; if ``s'`` changes some point's contact force at the step end by
  more than :data:`EVENT_FORCE_TOL` per foot corner (the airborne anchor that follows the point
  does not count), it applies ``s'`` and returns a discontinuous error, so Exudyn solves the step
  again with it. Guards against chattering: at most ``max_solves`` (:data:`EVENT_MAX_SOLVES`)
  solves per step, and a candidate that flips back to a state already tried in the step ends the
  iteration; the step is then accepted with the state of its last solve (counted in
  :attr:`ContactUpdate.n_guarded`). After the accepted step ``s_{n+1} = update_state(end, s_n)``
  (keeping the stick anchor of a state applied in a re-solve). An accepted step's end is thus a
  fixed point of ``update_state`` from ``s_n`` (up to the force tolerance) except at guarded
  steps. Accuracy and cost per dt: bench/RESULTS.md.

The interface (what :class:`~cbh_exu.simulation.run.Simulation` calls, in this order):

1. ``Simulation`` builds the robot and, when :attr:`ContactUpdate.resolves` is true, installs
   Exudyn's pre-step and PostNewton user functions that call :meth:`ContactUpdate.begin_attempt`
   and :meth:`ContactUpdate.after_solve`; :meth:`ContactUpdate.adjust_settings` adds the solver
   settings the policy needs (:func:`cbh_exu.simulation.solver_settings`).
2. :meth:`ContactUpdate.attach` (robot, initial ``q``, the start's contact states or None)
   once, after the system is assembled and placed at its start (:mod:`cbh_exu.simulation.start`).
3. Per step: :meth:`begin_attempt` at every attempt, :meth:`after_solve` after every converged
   Newton solve (its first return value > 0 re-solves the step), and :meth:`step` once for the
   accepted step: it sets the states of the next step and returns what the recorder stores.

A policy instance serves one simulation. A new policy subclasses :class:`ContactUpdate` (or one of
the two) and is passed as ``Simulation(p, update=MyUpdate())``; it changes no other file.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

from .. import contact as cl

if TYPE_CHECKING:
    import exudyn as exu
    import numpy as np

    from ..robots.protocol import HopperModel

#: [N] change of a contact point's force per foot corner, |ΔF_x| + |ΔF_z| at the step end, that
#: makes :class:`EventUpdate` re-solve the step (per corner: contact.points 2 and 4 decide alike;
#: also the discontinuous-iteration tolerance)
EVENT_FORCE_TOL = 1e-6
#: Newton solves per step at most with :class:`EventUpdate` (the first one included)
EVENT_MAX_SOLVES = 3

#: (F_x [N], F_z [N], state code) of every contact point after an accepted step (recorded)
PointForces = list[tuple[float, float, int]]
#: (point, x [m], z [m], vx [m/s], vz [m/s]) of every contact point (robot.points_kinematics;
#: the spatial robot's: (point, x, y, z, vx, vy, vz), read by its ``contact_law``)
PointsKinematics = list[tuple]


def state_key(s: cl.ContactState) -> tuple:
    """The part of a contact state that decides the force law (not the airborne anchor)."""
    return (s.stance, s.sliding, s.slide_dir)


def foot_key(q, qt) -> tuple[float, ...]:
    """The foot's coordinates and rates (x, z, pitch): what the contact kinematics depend on
    (the spatial robot: its position x, z and lateral coordinate, a key of the same solve)."""
    return (q[0], q[1], q[2], qt[0], qt[1], qt[2])


class ContactUpdate(ABC):
    """A contact-update policy: when the contact points' discrete states advance (module doc).

    Subclasses implement :meth:`step`; a policy that re-solves steps sets :attr:`resolves` and
    implements :meth:`begin_attempt` and :meth:`after_solve`.
    """

    #: the ``sim.contact_update`` value this policy implements
    mode: ClassVar[str] = ""
    #: whether the policy re-solves steps (Simulation then installs the pre-step and PostNewton
    #: user functions and the policy's discontinuous-iteration settings apply)
    resolves: ClassVar[bool] = False

    def __init__(self) -> None:
        self.robot: HopperModel | None = None
        self.n_resolves = 0  # re-solves requested for a contact switch
        self.n_guarded = 0  # steps accepted by a guard with a state that would switch again

    # -- set-up ---------------------------------------------------------------------------------
    def adjust_settings(self, ss: exu.SimulationSettings) -> None:  # noqa: B027 -- optional hook
        """Solver settings the policy needs (called by ``solver_settings``; default none)."""

    def attach(self, robot: HopperModel, q0: np.ndarray,
               states: Sequence[cl.ContactState] | None = None) -> None:
        """Take ``robot`` (assembled) and set its initial contact states at ``q0``: airborne,
        anchored where each point is, or ``states`` (a start that stands on the ground,
        :func:`cbh_exu.simulation.start.place`)."""
        if self.robot is not None:
            raise RuntimeError(f"{type(self).__name__} already serves a simulation")
        self.robot = robot
        if states is None:
            robot.reset_contact_states(q0)
        else:
            self.set_states(states)

    @property
    def start_states(self) -> list[cl.ContactState]:
        """``s_n``: the states the current step started from (as accepted after the last step)."""
        return [pt.state for pt in self.robot.points]

    def set_states(self, states: Sequence[cl.ContactState]) -> None:
        """Give the robot's contact points these states (and its symbolic contact, if any)."""
        for pt, st in zip(self.robot.points, states, strict=True):
            pt.state = st
        sym = getattr(self.robot, "symbolic_contact", None)
        if sym is not None:
            sym.set_states(self.robot.points)

    # -- per step ------------------------------------------------------------------------------

    def restart(self, states: Sequence[cl.ContactState]) -> None:
        """The run restarts (a checkpoint of the FMU): ``states`` are the contact points' states
        at the start of the next step."""
        self.set_states(states)
    def begin_attempt(self, t: float) -> None:  # noqa: B027 -- optional hook
        """An attempt of the step ending at ``t`` starts (every attempt, also after a step
        reduction): only for policies that :attr:`resolves`."""

    def after_solve(self, t: float, q: np.ndarray, qt: np.ndarray) -> tuple[float, float]:
        """After a converged Newton solve of the step to ``t`` (only if :attr:`resolves`):
        (discontinuous error, recommended step [s] or -1). An error > 0 solves the step again."""
        return 0.0, -1.0

    @abstractmethod
    def step(self, t: float, q: np.ndarray, qt: np.ndarray) -> PointForces:
        """The step to ``t`` is accepted with end state ``q``, ``qt``: set the states of the next
        step; return (F_x, F_z, code) of every point for its new state (what is recorded)."""


class StepUpdate(ContactUpdate):
    """``"step"``: the state advances once after every accepted step (a lag of one step)."""

    mode = "step"

    def step(self, t: float, q: np.ndarray, qt: np.ndarray) -> PointForces:
        """``robot.step_contact`` (one kinematics pass) or ``update_contact_states`` + forces."""
        robot = self.robot
        step = getattr(robot, "step_contact", None)
        if step is not None:
            return step(q, qt)
        robot.update_contact_states(q, qt)
        return [(fx, fz, pt.state.code) for (fx, fz), pt in
                zip(robot.contact_forces(q, qt), robot.points, strict=True)]


class EventUpdate(ContactUpdate):
    """``"event"``: event-consistent steps, re-solved when the end state switches the force law.

    ``max_solves``: Newton solves per step at most (the first included); ``force_tol`` [N]: the
    force change per foot corner that counts as a switch (also the discontinuous tolerance).
    """

    mode = "event"
    resolves = True

    def __init__(self, *, max_solves: int = EVENT_MAX_SOLVES,
                 force_tol: float = EVENT_FORCE_TOL) -> None:
        super().__init__()
        self.max_solves = max_solves
        self.force_tol = force_tol
        self._accepted: list[cl.ContactState] = []  # s_n of the current step
        self._tried: list[list[tuple]] | None = None  # force-law keys tried per point (lazy)
        self._changed: set[int] = set()  # points whose state a re-solve of this step applied
        self._solves = 0  # Newton solves of this step attempt
        self._dirty = False  # a solve of this step ran with states other than s_n
        self._end: tuple | None = None  # last accepted solve: (foot q/qt, kinematics, s')
        self.law = cl  # the robot's contact law (attach): force/update_state of its kinematics

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:  # noqa: B027 -- optional hook
        """Exudyn's discontinuous iteration re-solves a step while :meth:`after_solve` asks."""
        dc = ss.timeIntegration.discontinuous
        dc.iterationTolerance = self.force_tol
        dc.maxIterations = self.max_solves + 1  # after_solve ends it earlier
        dc.ignoreMaxIterations = True
        dc.useRecommendedStepSize = True

    def attach(self, robot: HopperModel, q0: np.ndarray,
               states: Sequence[cl.ContactState] | None = None) -> None:
        """As :meth:`ContactUpdate.attach`; the initial states are the first ``s_n``."""
        super().attach(robot, q0, states)
        self._accepted = [pt.state for pt in robot.points]
        # the planar law takes a point's (x, z, vx, vz); a robot with another law names it
        # (the spatial robot: cbh_exu.contact.SpatialLaw of (x, y, z, vx, vy, vz))
        self.law = getattr(robot, "contact_law", cl)

    @property
    def start_states(self) -> list[cl.ContactState]:
        """``s_n`` (a re-solve may have given the points other states meanwhile)."""
        return list(self._accepted)

    def restart(self, states: Sequence[cl.ContactState]) -> None:
        """As :meth:`ContactUpdate.restart`; ``states`` are also the next step's ``s_n``."""
        super().restart(states)
        self._accepted = list(states)
        self._dirty = False
        self._tried = None

    def begin_attempt(self, t: float) -> None:  # noqa: B027 -- optional hook
        """Every attempt of a step (also after a step reduction) starts from ``s_n``."""
        if self._dirty:
            self.set_states(self._accepted)
            self._dirty = False
        self._tried = None
        self._changed = set()
        self._solves = 0
        self._end = None

    def switch_proposals(self, kin: PointsKinematics
                 ) -> tuple[list[cl.ContactState], list[tuple[int, cl.ContactState]], float]:
        """For the points' kinematics at a solve's end: ``s' = update_state(end, s_n)`` of every
        point, the (index, s') that change its force by more than ``force_tol`` per corner, and
        the sum of those force changes [N]."""
        pc = self.robot.p.contact
        acc = self._accepted
        law = self.law
        news = []
        jump_total = 0.0
        proposals = []
        for j, (pt, *k) in enumerate(kin):
            new = law.update_state(*k, acc[j], pc)
            news.append(new)
            if state_key(new) == state_key(pt.state):
                continue
            f_old = law.force(*k, pt.state, pc)
            f_new = law.force(*k, new, pc)
            jump = sum(abs(a - b) for a, b in zip(f_new, f_old, strict=True))  # per corner
            if jump > self.force_tol:
                proposals.append((j, new))
                jump_total += jump
        return news, proposals, jump_total

    def after_solve(self, t: float, q: np.ndarray, qt: np.ndarray) -> tuple[float, float]:
        """Re-solve with ``s'`` when it switches some point's force law (module doc).

        A solve it accepts is remembered (foot coordinates, point kinematics and ``s'``) so that
        :meth:`step` of that step reuses them.
        """
        self._solves += 1
        kin = self.robot.points_kinematics(q, qt)
        news, proposals, jump_total = self.switch_proposals(kin)
        if proposals:
            if self._tried is None:
                self._tried = [[state_key(st)] for st in self._accepted]
            tried = self._tried
            if self._solves >= self.max_solves or any(
                    state_key(new) in tried[j] for j, new in proposals):
                self.n_guarded += 1  # accepted; step() sets update_state(end, s_n)
            else:
                states = [pt.state for pt in self.robot.points]
                for j, new in proposals:
                    states[j] = new
                    tried[j].append(state_key(new))
                    self._changed.add(j)
                self.set_states(states)
                self._dirty = True
                self._end = None
                self.n_resolves += 1
                return max(jump_total, 2.0 * self.force_tol), -1.0
        self._end = (foot_key(q, qt), kin, news)
        return 0.0, -1.0

    def step(self, t: float, q: np.ndarray, qt: np.ndarray) -> PointForces:
        """``s_{n+1} = update_state(end, s_n)``, keeping a re-solve's stick anchor."""
        robot = self.robot
        pc = robot.p.contact
        law = self.law
        end = self._end
        if end is not None and end[0] == foot_key(q, qt):  # the solve after_solve accepted
            _, kin, news = end
        else:
            kin = robot.points_kinematics(q, qt)
            news = [law.update_state(*k, s_n, pc)
                    for (_, *k), s_n in zip(kin, self._accepted, strict=True)]
        out = []
        states = []
        for j, ((pt, *k), new) in enumerate(zip(kin, news, strict=True)):
            if j in self._changed and state_key(new) == state_key(pt.state):
                new = pt.state  # keep the anchor the re-solved step used
            states.append(new)
            f = law.force(*k, new, pc)  # (F_x, F_z) or (F_x, F_y, F_z): F_x and F_z recorded
            out.append((pt.corners * f[0], pt.corners * f[-1], new.code))
        self.set_states(states)
        self._dirty = False
        self._accepted = states
        self._changed = set()
        self._end = None
        return out


#: ``sim.contact_update`` mode (resolved, :attr:`HopperParams.contact_update_mode`) -> policy
POLICIES: dict[str, type[ContactUpdate]] = {"step": StepUpdate, "event": EventUpdate}


def policy_for(mode: str) -> ContactUpdate:
    """A new policy for a resolved ``sim.contact_update`` mode (``"step"`` or ``"event"``)."""
    try:
        return POLICIES[mode]()
    except KeyError:
        raise ValueError(f"unknown contact update {mode!r} (known: {', '.join(POLICIES)})"
                         ) from None
