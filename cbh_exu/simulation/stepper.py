"""Step-by-step driving of a :class:`~cbh_exu.simulation.run.Simulation` (for the FMU and masters).

A :class:`Stepper` advances the system one communication step at a time **without restarting
Exudyn's integrator**: the solver is initialized once and one ``solver.SolveSteps`` call runs on a
worker thread for the whole run. The post-step function pauses that thread at every
communication point (it waits on an event while the master works) and, when released, moves
``solver.it.endTime`` on to the next communication point, so Exudyn never leaves ``SolveSteps``.
The stepper reuses the simulation whole (its robot, contact-update policy, user functions and
recorder) and :func:`solver_settings`, so the physics is exactly that of
:func:`cbh_exu.simulation.run.simulate`; it pauses in a step callback
(:meth:`~cbh_exu.simulation.run.Simulation.add_step_callback`), i.e. after the step's re-solves, its
contact update and its record.

Why not one ``SolveSteps`` call per communication step
------------------------------------------------------
That works (the integrator state carries over), but Exudyn refreshes the modified-Newton
Jacobian at the start of every call: the next step converges to a slightly different point inside
the Newton tolerance (~1e-12 in q), sometimes without the step-size halving the continuous run
needed at a contact kink; the hopping dynamics amplifies this to ~1e-4 in q within a second. With
the paused thread, runs at communication steps that are multiples of the solver's step are
identical to the continuous run (bit for bit where the continuous run's steps land on the
communication points; measured in tests/sim/test_stepper.py).

Float round-off of the end times
--------------------------------
Exudyn advances its time by repeated addition (``t += dt``): after ``k`` steps the time is that
sum (e.g. 0.009000000000000001), not ``k·dt``. A communication point on the step grid is
converted into the time the solver itself reaches after the corresponding number of steps (the
same sum), so the last step of an interval is neither shortened by a few ulps nor followed by a
micro-step of ~1e-18 s.

Communication steps that are not multiples of ``sim.dt``
-------------------------------------------------------
A communication step ``h`` that is a multiple of ``sim.dt`` is integrated with steps of ``sim.dt``
(as above). Any other ``h`` > 0 is split into ``n = ceil(h / sim.dt)`` equal sub-steps of
``h / n`` <= ``sim.dt`` that end exactly on the communication point: the solver's step
(``it.maxStepSize`` and ``it.currentStepSize``) is set to ``h / n`` for that interval and back to
``sim.dt`` for the next multiple. A run at such steps is a run at the smaller step (measured:
bit-identical to ``simulate`` with ``sim.dt = h / n`` in tests/sim/test_stepper.py), so it is at
least as accurate as one at ``sim.dt``; the cost is the larger number of solver steps.

Other details
-------------
- ``SolveSteps`` calls the post-step function at its start (t = 0) as well as after every step;
  the simulation's post-step function skips that call (not a step), as in the continuous run.
- A communication point is reached when the solver's time is within :data:`END_TOL` of it (the
  tolerance with which Exudyn itself ends ``SolveSteps``); steps shorter than :data:`MIN_STEP` are
  refused for that reason (:meth:`Stepper.step_problem`).
- Where the continuous run had halved its step (Newton failure at a contact kink) its step
  times can fall off the ``sim.dt`` grid; a communication point there cuts a step, and the runs
  part (by ~1e-3 in q over the following second in a trial).
- An invalid request (a step that does not start where the model is, a non-finite or negative
  size) raises ``ValueError`` and changes nothing; a solver failure ends the run:
  :attr:`Stepper.failure` says why, and every later step returns False until
  :meth:`Stepper.initialize` or :meth:`Stepper.set_state`.
- :meth:`get_state` / :meth:`set_state` are exact: a state is the journal of everything done since
  initialization (steps and commands) plus a snapshot for checking; :meth:`set_state` rebuilds the
  model and replays the journal. (Exudyn's system state alone is not enough: the generalized-α
  algorithmic accelerations and the Newton Jacobian inside the solver cannot be set from
  Python.) Replaying costs the simulated time from t = 0 up to the state.
"""

from __future__ import annotations

import atexit
import logging
import math
import threading
import weakref
from typing import Any

import exudyn as exu
import numpy as np

from ..checks import validate
from ..params import HopperParams
from .run import Simulation, solver_settings

log = logging.getLogger(__name__)

#: Names of the scalar outputs of :meth:`Stepper.outputs` besides the per-contact-point ones.
OUTPUT_NAMES = ("foot_x", "foot_z", "foot_pitch", "head_x", "head_z", "rotor_angle",
                "rotor_speed", "forward_speed")
#: the spatial robot's outputs beyond those (after the contact outputs: the planar outputs keep
#: their order)
LATERAL_OUTPUT_NAMES = ("foot_y", "foot_yaw", "foot_roll")


#: [s] the solver's time counts as at a communication point within this distance of it: Exudyn
#: ends ``SolveSteps`` when its time is within 1e-10 s of ``it.endTime``, so the stepper must hand
#: over to the master no later than that.
END_TOL = 1e-10
#: [s] shortest communication step: a step shorter than a few END_TOL cannot be integrated.
MIN_STEP = 1e-9


def contact_output_names(n_points: int) -> list[str]:
    """``contact{j}_fn``, ``contact{j}_ft``, ``contact{j}_state`` for j = 0 … n_points-1."""
    return [f"contact{j}_{k}" for j in range(n_points) for k in ("fn", "ft", "state")]


def n_contact_points(p: HopperParams) -> int:
    """The robot's number of contact points: the spatial robot's four foot corners, the planar
    robot's ``contact.points``."""
    return 4 if p.robot.kind == "spatial" else int(p.contact.points)


def output_names(p: HopperParams) -> list[str]:
    """Every output of :meth:`Stepper.outputs` for the robot of ``p``, in the FMU's order:
    :data:`OUTPUT_NAMES`, the contact points' (:func:`contact_output_names`) and, for the
    spatial robot, :data:`LATERAL_OUTPUT_NAMES`."""
    names = list(OUTPUT_NAMES) + contact_output_names(n_contact_points(p))
    return names + list(LATERAL_OUTPUT_NAMES) if p.robot.kind == "spatial" else names


_LIVE: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _close_live_steppers() -> None:
    """End paused solver threads before the interpreter finalizes (a thread parked inside
    Exudyn's SolveSteps at exit can corrupt the heap while Python tears down)."""
    for stepper in list(_LIVE):
        try:
            stepper.close()
        except Exception:  # noqa: BLE001 -- best effort at exit
            pass


class StepperError(RuntimeError):
    """The solver failed or the state became invalid during a step."""


class Stepper:
    """A simulation advanced communication step by communication step.

    ``Stepper(params).initialize()`` builds the robot (through :class:`Simulation`) and initializes
    the solver at t = 0; :meth:`do_step` advances from ``t`` to ``t + h``; :meth:`close` ends the
    solver thread (also done by :meth:`initialize` and when the object is collected).
    ``record=False`` skips the trajectory recorder (constant memory for long FMU runs); the physics
    is the same.
    """

    def __init__(self, params: HopperParams, *, record: bool = True):
        self.p = validate(params)
        self.record = record
        self.sim: Simulation | None = None
        self.robot = None
        self.solver: exu.MainSolverImplicitSecondOrder | None = None
        self.settings: exu.SimulationSettings | None = None
        self.time = 0.0
        self.omega_command = float(self.p.design.omega)
        self.failure = ""
        self.steps = 0  # accepted integrator steps
        self._journal: list[tuple] = []
        self._thread: threading.Thread | None = None
        self._pending_omega: float | None = None

    # ----------------------------------------------------------------------------------------
    def initialize(self) -> Stepper:
        """Build the robot and initialize the solver at t = 0 (can be called again to restart)."""
        self.close()
        self.sim = Simulation(self.p, record=self.record)
        self.robot = self.sim.robot
        self.settings = solver_settings(self.p, self.sim.n_steps, self.robot, self.sim.update)
        self.solver = exu.MainSolverImplicitSecondOrder()
        self.sim.add_step_callback(self._on_step)
        if not self.solver.InitializeSolver(self.robot.mbs, self.settings):
            raise StepperError("Exudyn could not initialize the solver")
        self._dt = float(self.solver.it.maxStepSize)
        self.time = 0.0
        self.steps = 0
        self.failure = ""
        self._journal = []
        self.omega_command = float(self.p.design.omega)
        self._pending_omega = None
        self._target = 0.0
        self._sub = self._dt  # the solver's step for the current interval (see module doc)
        self._next_sub = self._dt
        self._stop = False
        self._go = threading.Event()
        self._paused = threading.Event()
        self._thread = None
        return self

    def close(self) -> None:
        """End the solver thread, finalize the solver, drop the Exudyn system (idempotent)."""
        th = self._thread
        if th is not None and th.is_alive():
            self._stop = True
            self._paused.clear()
            self._go.set()
            th.join(timeout=60.0)
        self._thread = None
        if self.solver is not None and self.robot is not None:
            try:
                self.solver.FinalizeSolver(self.robot.mbs, self.settings)
            except Exception:  # noqa: BLE001 -- closing must not raise
                pass
        if self.robot is not None:
            try:
                if self.sim is not None:
                    self.sim.detach()
                self.robot.SC.Reset()
            except Exception:  # noqa: BLE001
                pass
        self.solver = None
        self.robot = None
        self.sim = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass

    # ----------------------------------------------------------------------------------------
    def _end_time(self, target: float, step: float) -> float:
        """``target`` expressed on the solver's accumulated time grid of ``step`` when it lies on
        it (the solver then lands on it without a shortened last step)."""
        t = float(self.solver.it.currentTime)
        n = round((target - t) / step)
        if n >= 1 and abs(t + n * step - target) <= 1e-6 * step:
            for _ in range(n):
                t += step  # the same additions the solver makes
            return t
        return target

    def _sub_step(self, h: float) -> float:
        """The solver step for a communication step ``h``: ``sim.dt`` for a multiple of it, else
        ``h / ceil(h / sim.dt)`` (equal sub-steps of at most ``sim.dt``)."""
        k = h / self._dt
        if round(k) >= 1 and abs(k - round(k)) <= 1e-6 * max(1.0, k):
            return self._dt
        return h / math.ceil(k)

    def _resume(self) -> bool:
        """In the solver thread, when the master released it: apply commands, set the end time."""
        if self._stop:
            return False
        if self._pending_omega is not None:
            self._apply_omega(self._pending_omega)
            self._pending_omega = None
        sub = self._next_sub
        if sub != self._sub:  # the interval needs another solver step (not a multiple of sim.dt)
            self.solver.it.maxStepSize = sub
            self.solver.it.currentStepSize = sub
            self._sub = sub
        self.solver.it.endTime = self._end_time(self._target, sub)
        return True

    def _solver_thread(self) -> None:
        try:
            self._go.wait()
            self._go.clear()
            if not self._resume():
                return
            ok = bool(self.solver.SolveSteps(self.robot.mbs, self.settings))
            self.steps = self.sim.steps
            if not ok and not self.failure and not self._stop:
                self.failure = self.sim.failure  # the simulation's checks stopped it
            if not ok and not self.failure and not self._stop:
                self.failure = (f"solver did not converge (stopped at"
                                f" t = {float(self.solver.it.currentTime):.6g} s)")
        except BaseException as exc:  # noqa: BLE001 -- reported to the master
            msg = str(exc).strip().splitlines()
            self.failure = f"solver error: {msg[-1] if msg else exc!r}"
        finally:
            if not self.failure and not self._stop:
                self.failure = "the solver ended unexpectedly"
            if self.failure:
                log.debug("stepper run ended at step %d: %s", self.steps, self.failure)
            self._paused.set()

    def _on_step(self, t: float, q: np.ndarray, qt: np.ndarray) -> bool:
        """Step callback of the simulation (after its contact update and record): at a
        communication point hand over to the master and wait for the next :meth:`do_step`."""
        self.steps = self.sim.steps
        if t >= float(self.solver.it.endTime) - END_TOL:
            self._paused.set()
            self._go.wait()
            self._go.clear()
            return self._resume()
        return True

    def step_problem(self, t: float, h: float) -> str:
        """Why :meth:`do_step` ``(t, h)`` cannot be done ("" when it can), one sentence."""
        if not (isinstance(t, (int, float)) and math.isfinite(t)):
            return f"the communication point t must be a finite number [s] (got {t!r})"
        if not (isinstance(h, (int, float)) and math.isfinite(h)) or h < 0:
            return f"the communication step h must be a finite number >= 0 [s] (got {h!r})"
        if 0 < h < MIN_STEP:
            return (f"the communication step h = {h!r} s is shorter than {MIN_STEP:g} s, the"
                    " shortest step the solver can take")
        if abs(t - self.time) > 1e-9 * max(1.0, abs(t)) + END_TOL:
            return (f"the step starts at t = {t!r} s but the model is at t = {self.time!r} s"
                    " (steps must be contiguous)")
        return ""

    def do_step(self, t: float, h: float) -> bool:
        """Advance from ``t`` (the current time) by ``h`` [s] (any h > 0: a multiple of
        ``sim.dt`` is integrated at ``sim.dt``, another h in equal sub-steps of at most ``sim.dt``).

        Raises ``ValueError`` (changing nothing) for a request :meth:`step_problem` refuses.
        Returns False (and sets :attr:`failure`) when the solver failed; the stepper then stays
        failed until :meth:`initialize` or :meth:`set_state`.
        """
        if self.solver is None:
            raise StepperError("call initialize() first")
        if self.failure:
            return False
        problem = self.step_problem(t, h)
        if problem:
            raise ValueError(problem)
        if h == 0:
            return True
        self._next_sub = self._sub_step(h)
        self._journal.append(("step", t, h))
        self._target = t + h
        if self._thread is None:
            self._thread = threading.Thread(target=self._solver_thread, daemon=True,
                                            name="cbh_exu-stepper")
            self._thread.start()
            _LIVE.add(self)
        self._paused.clear()
        self._go.set()
        self._paused.wait()
        self.time = t + h
        return not self.failure

    # ----------------------------------------------------------------------------------------
    def set_omega_command(self, w: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (magnitude; ``head.direction`` gives the sense).

        Takes effect at the next :meth:`do_step`.
        """
        w = float(w)
        if not math.isfinite(w):
            raise ValueError(f"omega_command must be finite (got {w!r})")
        if w == self.omega_command:
            return  # unchanged: touching the system item would refresh the Newton Jacobian
        self.omega_command = w
        self._journal.append(("omega", w))
        self._pending_omega = w  # applied in the solver thread when it resumes

    def _apply_omega(self, w: float) -> None:
        self.sim.set_omega_command(w)  # through the spin-up while it lasts

    # ----------------------------------------------------------------------------------------
    def state_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """Current q and q̇."""
        sd = self.robot.mbs.systemData
        return np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())

    def outputs(self) -> dict[str, float]:
        """Foot x, z, pitch, head x, z, rotor angle and speed, forward speed, contact data and,
        for the spatial robot, the foot's y, yaw and roll (:func:`output_names`).

        Rotor angle and speed are relative to the head and counted in the commanded sense
        (``head.direction``·φ), so ``rotor_speed`` tends to ``omega_command``. ``contact{j}_fn`` /
        ``_ft`` are the normal and tangential (forward) force [N] of contact point j (back to
        front; the spatial robot's corners: back left, back right, front left, front right), and
        ``contact{j}_state`` its code (0 air, 1 stick, 2 slide). The foot's signals are the
        robot's (``foot_outputs``: a planar robot's ``q[0:3]``, the spatial robot's kinematics).
        """
        q, qt = self.state_vectors()
        head_x, head_z, rotor_angle, rotor_speed = self.robot.head_rotor(q, qt)
        d = self.p.head.direction
        foot = self.robot.foot_outputs(q, qt)
        out = {
            "foot_x": foot["foot_x"], "foot_z": foot["foot_z"], "foot_pitch": foot["foot_pitch"],
            "head_x": head_x, "head_z": head_z,
            "rotor_angle": d * rotor_angle, "rotor_speed": d * rotor_speed,
            "forward_speed": foot["forward_speed"],
        }
        for j, (fx, fz) in enumerate(self.robot.contact_forces(q, qt)):
            out[f"contact{j}_fn"] = float(fz)
            out[f"contact{j}_ft"] = float(fx)
            out[f"contact{j}_state"] = int(self.robot.points[j].state.code)
        for name in LATERAL_OUTPUT_NAMES:
            if name in foot:
                out[name] = foot[name]
        return out

    # ----------------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """An exact, restorable state (journal of the run so far plus a check snapshot)."""
        q, qt = self.state_vectors()
        return {"journal": list(self._journal), "time": self.time, "failure": self.failure,
                "q": q.tolist(), "qt": qt.tolist()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Return to a state of :meth:`get_state` (rebuild, replay the journal, verify)."""
        self.initialize()
        for entry in state["journal"]:
            if entry[0] == "omega":
                self.set_omega_command(entry[1])
            else:
                self.do_step(entry[1], entry[2])
        self.failure = state.get("failure", self.failure)
        q, qt = self.state_vectors()
        if not (np.array_equal(q, np.asarray(state["q"]))
                and np.array_equal(qt, np.asarray(state["qt"]))):
            raise StepperError("replaying the journal did not reproduce the saved state")

    def trajectory(self):
        """The recorded trajectory (``record=True``), as :meth:`Simulation.trajectory`."""
        return self.sim.trajectory()
