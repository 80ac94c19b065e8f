"""Run a hopper simulation: build the robot, integrate in time, record the trajectory.

Integration settings that matter (measured, see ``bench/``):

- implicit generalized-α (``sim.spectral_radius`` = ρ∞) at a **fixed** step ``sim.dt``; Exudyn's
  automatic step size is switched off so that runs are reproducible and timings comparable;
- modified Newton (the Jacobian is reused while it converges) with relative tolerance
  ``sim.newton_rel_tol``; the dense linear solver for the kinematic tree (20-odd minimal
  coordinates), sparse LU with the constant mass matrix reused for body assemblies (the robot's
  ``adjust_settings`` hook);
- the contact's discrete state (:mod:`cbh_exu.contact`) is constant during every Newton solve;
  a contact-update policy of :mod:`cbh_exu.simulation.contact_update` decides where it advances
  (``sim.contact_update``: ``"step"`` after every step, or ``"event"``, event-consistent steps
  re-solved at a contact switch; ``"auto"``, the default, is ``"event"`` for every beam kind).

Where the run starts (``start.kind``: the stress-free shape or the static equilibrium) and the
rotor's spin-up (``start.spin_up_time``) are :mod:`cbh_exu.simulation.start`'s: one call at
construction and a step callback.

Hooks for drivers, tests and benches (no private member needed): ``Simulation(p, update=...)``
takes another :class:`~cbh_exu.simulation.contact_update.ContactUpdate`;
:meth:`Simulation.add_step_callback` calls a function after every accepted step;
:meth:`Simulation.post_step` is the post-step function (the
:class:`~cbh_exu.simulation.stepper.Stepper` pauses in a step callback);
:meth:`Simulation.run` takes modified solver settings and leaves its solver in
:attr:`Simulation.solver` (counters, timers).

A solver failure or a non-finite state ends the run as a failed :class:`Result` carrying the reason;
it never escapes as an exception. An interruption does: Ctrl-C (or a SIGTERM that a study turned
into an exception) during the solve stops the solver at the end of the current step and is raised
again after it returned (:func:`_deferred_signals`), instead of surfacing inside an Exudyn user
function as a "solver error".
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import exudyn as exu
import numpy as np

from ..checks import validate
from ..params import HopperParams, ParameterError
from ..robots.registry import build_robot
from ..signals import deferred
from . import start
from .contact_update import (
    ContactUpdate,
    policy_for,
)
from .recording import (
    Recorder,
    Result,
    Trajectory,
    run_size_problems,
)

log = logging.getLogger(__name__)

#: [s] wall time after which a run with ``progress=True`` shows a progress bar (on stderr)
PROGRESS_AFTER = 1.0
#: A step callback (:meth:`Simulation.add_step_callback`): ``fn(t, q, qt)`` after every accepted
#: step; returning False ends the run (as a failure) at that step.
StepCallback = Callable[[float, np.ndarray, np.ndarray], "bool | None"]


def solver_settings(p: HopperParams, n_steps: int, robot: Any = None,
                    update: ContactUpdate | None = None) -> exu.SimulationSettings:
    """Exudyn settings for a fixed-step implicit run of ``n_steps`` steps of ``sim.dt``.

    The contact-update policy ``update`` (default: the one of ``p.contact_update_mode``) adds
    its settings (:meth:`~cbh_exu.simulation.contact_update.ContactUpdate.adjust_settings`: the
    event update's discontinuous iteration). With a ``robot`` that has an ``adjust_settings(ss)``
    hook, the hook then adapts them to its formulation (e.g. the body chain's sparse solver and
    reused constant mass matrix).
    """
    s = p.sim
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = n_steps
    ti.endTime = n_steps * s.dt
    ti.automaticStepSize = False
    ti.adaptiveStep = True  # halve a step whose Newton fails (contact kinks), then recover
    ti.verboseMode = 0
    ti.stepInformation = 0
    ti.generalizedAlpha.spectralRadius = s.spectral_radius
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.newton.useModifiedNewton = True
    ti.newton.relativeTolerance = s.newton_rel_tol
    ti.newton.absoluteTolerance = s.newton_abs_tol
    ti.newton.maxIterations = s.newton_max_iter
    ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.show.computationTime = False
    ss.show.statistics = False
    ss.show.globalTimers = False
    # Exudyn's default raises the reference residual of the relative tolerance after the first
    # iteration; with the ANCF beam that reference grew 100-1000x within steps and Newton
    # accepted residuals of ~1e4 until the run broke down (ANCF 16, event, 2 ms). Off: the
    # chains give bitwise the same runs, ANCF runs converge at the same cost.
    ti.newton.adaptInitialResidual = False
    (update if update is not None else policy_for(p.contact_update_mode)).adjust_settings(ss)
    adjust = getattr(robot, "adjust_settings", None)
    if adjust is not None:
        adjust(ss)
    return ss


def check_run_size(p: HopperParams) -> None:
    """Raise :class:`ParameterError` when a run of ``p`` would record more than
    :data:`MAX_RECORD_BYTES` (builds the robot to count its coordinates: cheap next to a run)."""
    robot = build_robot(p)
    found = run_size_problems(p, robot.n, len(robot.points))
    if found:
        raise ParameterError("; ".join(found))


class Simulation:
    """A built robot with its recorder; :meth:`run` integrates from t = 0 to ``sim.t_end``.

    ``record=False`` keeps only the checks and the contact state machine in the post-step
    function (constant memory, e.g. for long FMU runs); the physics is the same. A recording run
    whose trajectory would exceed :data:`MAX_RECORD_BYTES` is refused (:class:`ParameterError`).
    ``physical=False`` skips the checks of :func:`cbh_exu.checks.physical_problems` (free flight
    without ground on purpose). ``progress=True`` shows a progress bar on stderr once the run
    has taken :data:`PROGRESS_AFTER` seconds (single runs of the CLI; never in sweep workers).

    The contact update is the policy :attr:`update` (module
    :mod:`cbh_exu.simulation.contact_update`); with one that
    :attr:`~cbh_exu.simulation.contact_update.ContactUpdate.resolves` (the event update) it also
    sets a pre-step and a PostNewton user function that call it. ``n_event_resolves`` counts the
    re-solves requested for a contact switch, ``n_event_guarded`` the steps accepted by the
    chattering guard (both 0 with the step update).
    """

    def __init__(self, p: HopperParams, *, record: bool = True, physical: bool = True,
                 progress: bool = False, robot: Any = None, update: ContactUpdate | None = None):
        """``robot``: a robot of ``p`` built by the caller (e.g. around a custom beam); default
        :func:`cbh_exu.robots.build_robot`. ``update``: a new contact-update policy (e.g. a
        subclass that records or checks); default the one of ``p.contact_update_mode``."""
        self.p = validate(p, physical=physical)
        self.record = record
        self._t_last = -math.inf
        self.robot = robot if robot is not None else build_robot(p)
        if record:
            found = run_size_problems(p, self.robot.n, len(self.robot.points))
            if found:
                raise ParameterError("; ".join(found))
        self.n_steps = max(1, int(round(p.sim.t_end / p.sim.dt)))
        self.progress = progress
        self._bar: Any = None
        self._tick_every = max(1, self.n_steps // 200)
        self._wall0 = time.perf_counter()
        cap = self.n_steps // p.sim.record_every + 2 if record else 2  # record=False: t = 0
        self._rec = Recorder(cap, self.robot.n, len(self.robot.points))
        self._steps = 0
        self.failure = ""
        self.solver: exu.MainSolverImplicitSecondOrder | None = None  # of the last run()
        self._signals: list[int] = []  # signals noted during the solve (signals.deferred)
        self._callbacks: list[StepCallback] = []
        self.update = update if update is not None else policy_for(p.contact_update_mode)
        mbs = self.robot.mbs
        mbs.SetPostStepUserFunction(self.post_step)
        if self.update.resolves:
            mbs.SetPreStepUserFunction(self._pre_step)
            mbs.SetPostNewtonUserFunction(self._post_newton)
        self.robot.mbs.Assemble()
        states = start.place(self.robot, self.p)  # start.kind: the state at t = 0 (start.py)
        q0 = np.array(self.robot.mbs.systemData.GetODE2Coordinates())
        self.update.attach(self.robot, q0, states)
        self._record(0.0, q0, np.array(self.robot.mbs.systemData.GetODE2Coordinates_t()))
        self._t_last = 0.0
        self.spin_up = start.spin_up(self.robot, self.p)  # start.spin_up_time > 0: the ramp
        if self.spin_up is not None:
            self.add_step_callback(self.spin_up)

    # -- public hooks -------------------------------------------------------------------------
    @property
    def event(self) -> bool:
        """Whether the contact update re-solves steps (``sim.contact_update = "event"``)."""
        return self.update.resolves

    @property
    def n_event_resolves(self) -> int:
        """Re-solves the contact update requested for a contact switch so far."""
        return self.update.n_resolves

    @property
    def n_event_guarded(self) -> int:
        """Steps accepted by the contact update's chattering guard so far."""
        return self.update.n_guarded

    @property
    def steps(self) -> int:
        """Accepted integrator steps so far."""
        return self._steps

    def add_step_callback(self, fn: StepCallback) -> None:
        """Call ``fn(t, q, qt)`` after every accepted step (after the contact update and the
        recorder, in the order added). ``fn`` returning False ends the run at that step as a
        failure (:attr:`failure`: its own if it set one, else "stopped by a step callback")."""
        self._callbacks.append(fn)

    def restart_at(self, t: float) -> None:
        """The solver restarts at time ``t`` [s] (a checkpoint of the FMU): its first call of
        the post-step function, at ``t``, is its start, not a step; a spin-up continues from
        ``t`` (not from its start)."""
        self._t_last = float(t)
        if self.spin_up is not None:
            self.spin_up.restart(self._t_last)

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] from the next step on (magnitude); ramped while a
        spin-up (``start.spin_up_time``) lasts."""
        if self.spin_up is not None:
            self.spin_up.set_command(omega, self._t_last)
        else:
            self.robot.set_omega_command(omega)

    def detach(self) -> None:
        """Unset the Exudyn user functions this simulation set (no run afterwards)."""
        mbs = self.robot.mbs
        mbs.SetPostStepUserFunction(0)
        if self.update.resolves:
            mbs.SetPreStepUserFunction(0)
            mbs.SetPostNewtonUserFunction(0)

    # -- recorder -------------------------------------------------------------------------------
    def _record(self, t: float, q: np.ndarray, qt: np.ndarray) -> None:
        forces = [(fx, fz, pt.state.code) for (fx, fz), pt in
                  zip(self.robot.contact_forces(q, qt), self.robot.points, strict=True)]
        self._rec.store(t, q, qt, forces)

    # -- Exudyn user functions ------------------------------------------------------------------
    def _pre_step(self, mbs: exu.MainSystem, t: float) -> bool:
        self.update.begin_attempt(t)
        return True

    def _post_newton(self, mbs: exu.MainSystem, t: float) -> list[float]:
        sd = mbs.systemData
        err, step = self.update.after_solve(t, sd.GetODE2Coordinates(),
                                            sd.GetODE2Coordinates_t())
        return [err, step]

    def post_step(self, mbs: exu.MainSystem, t: float) -> bool:
        """Exudyn's post-step function: check the state, advance the contact update, record,
        call the step callbacks; False stops the solver (:attr:`failure` says why)."""
        if self._signals:  # Ctrl-C/SIGTERM noted: stop here, run() raises it again
            return False
        if t <= self._t_last:  # Exudyn also calls it once at t = 0: not a step
            return True
        self._t_last = t
        sd = mbs.systemData
        q = sd.GetODE2Coordinates()
        qt = sd.GetODE2Coordinates_t()
        if not math.isfinite(float(q.sum()) + float(qt.sum())):  # NaN or inf anywhere
            self.failure = f"non-finite state at t = {t:.6g} s"
            return False
        if abs(q[0]) > 1e3 or abs(q[1]) > 1e3:
            self.failure = f"foot left the domain (|x| or |z| > 1 km) at t = {t:.6g} s"
            return False
        self._steps += 1
        forces = self.update.step(t, q, qt)
        if not math.isfinite(sum(fx + fz for fx, fz, _ in forces)):
            self.failure = f"non-finite contact force at t = {t:.6g} s"
            return False
        if self.record and self._steps % self.p.sim.record_every == 0:
            self._rec.store(t, q, qt, forces)
        if self.progress and self._steps % self._tick_every == 0:
            self._tick(t)
        for fn in self._callbacks:
            if fn(t, q, qt) is False:
                if not self.failure:
                    self.failure = f"stopped by a step callback at t = {t:.6g} s"
                return False
        return True

    def _tick(self, t: float) -> None:
        """Progress bar of the simulated time; tqdm shows it once the run has taken
        PROGRESS_AFTER s (its ``delay``), with the elapsed time counted from the start."""
        if self._bar is None:
            import sys

            from tqdm import tqdm

            self._bar = tqdm(total=float(self.p.sim.t_end), initial=float(t), desc="simulate",
                             unit="s", file=sys.stderr, mininterval=0.5, dynamic_ncols=True,
                             delay=max(0.0, PROGRESS_AFTER - (time.perf_counter() - self._wall0)),
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.3g} of"
                                        " {total:.3g} s simulated [{elapsed}<{remaining}]")
        self._bar.update(float(t) - self._bar.n)

    def _close_bar(self) -> None:
        if self._bar is not None:
            if math.isfinite(self._t_last):
                self._bar.update(self._t_last - self._bar.n)  # where the run ended
            self._bar.close()
            self._bar = None

    def trajectory(self) -> Trajectory:
        """The samples recorded so far (t = 0 and every ``sim.record_every``-th step)."""
        return self._rec.trajectory()

    def run(self, settings: exu.SimulationSettings | None = None) -> Result:
        """Integrate to ``sim.t_end``; failures become a failed :class:`Result`.

        ``settings``: Exudyn settings to use instead of :func:`solver_settings` (benches that
        switch on timers or change the step control). The solver stays in :attr:`solver`.
        """
        p = self.p
        if settings is None:
            settings = solver_settings(p, self.n_steps, self.robot, self.update)
        solver = self.solver = exu.MainSolverImplicitSecondOrder()
        t0 = self._wall0 = time.perf_counter()
        reason = ""
        try:
            with deferred() as noted:
                self._signals = noted
                ok = solver.SolveSystem(self.robot.mbs, settings)
            if not ok:
                reason = "solver did not converge"
        except Exception as exc:  # noqa: BLE001 -- any solver failure is a failed result
            ok = False
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            reason = "solver error: " + (" | ".join(lines[:2]) if lines else repr(exc))
        finally:
            self._close_bar()
        wall = time.perf_counter() - t0
        if self.failure:
            ok, reason = False, self.failure
        if ok and self._steps < self.n_steps:
            ok, reason = False, f"stopped after {self._steps} of {self.n_steps} steps"
        newton = int(getattr(solver.it, "newtonStepsCount", 0))
        log.debug("run of %d steps in %.3g s: ok=%s %s, %d Newton iterations, %d event re-solves,"
                  " %d guarded", self._steps, wall, ok, reason, newton, self.n_event_resolves,
                  self.n_event_guarded)
        return Result(p, ok, reason, self.trajectory(), self.robot, wall, newton, self._steps)


def simulate(p: HopperParams, *, physical: bool = True, progress: bool = False) -> Result:
    """Build and run one simulation: its :class:`Result` (the trajectory and the robot; the
    metrics are :func:`cbh_exu.analysis.metrics.compute_metrics`'s, or :func:`cbh_exu.evaluate`'s
    for a design).

    ``physical`` and ``progress`` as for :class:`Simulation`. Invalid parameters (also an absurd
    run size) and a design that cannot be built give a failed result with the reason.
    """
    t0 = time.perf_counter()
    try:
        sim = Simulation(p, physical=physical, progress=progress)
    except Exception as exc:  # noqa: BLE001 -- a design that cannot be built is a failed result
        return Result(p, False, f"build error: {exc}", None, None, time.perf_counter() - t0)
    return sim.run()


def real_time_factor(res: Result) -> float:
    """Simulated seconds per wall-clock second."""
    return res.params.sim.t_end / res.wall_time if res.wall_time > 0 else math.inf
