"""Run a hopper simulation: build the robot, integrate in time, record the trajectory.

Integration settings that matter (measured, see ``bench/``):

- implicit generalized-α (``sim.spectral_radius`` = ρ∞) at a **fixed** step ``sim.dt``; Exudyn's
  automatic step size is switched off so that runs are reproducible and timings comparable;
- modified Newton (the Jacobian is reused while it converges) with relative tolerance
  ``sim.newton_rel_tol``; the dense linear solver for the kinematic tree (20-odd minimal
  coordinates), sparse LU with the constant mass matrix reused for body assemblies (the robot's
  ``adjust_settings`` hook);
- the contact's discrete state (:mod:`cbh_exu.contact`) is constant during every Newton solve;
  ``sim.contact_update`` decides where it advances (``"auto"``, the default: ``"event"`` for the
  ANCF beam, ``"step"`` for the chains; :attr:`cbh_exu.params.HopperParams.contact_update_mode`):

  - ``"step"`` (the chains' default): in the post-step function, ``s_{n+1} = update_state(end of
    step n+1, s_n)``. The step that crosses a switching condition (touchdown, lift-off, stick/slide,
    slide direction) is solved with the old state; the new one acts from the next step on (a lag of
    one step: on the report's robot -2.2 % forward speed at dt = 1e-3, -6.4 % at 2.5e-3,
    bench/RESULTS.md).
  - ``"event"``: event-consistent steps (every beam kind: the foot is ``q[0:3]`` in each robot). A
    pre-step function restores the step's start state ``s_n`` on every attempt of a step. After each
    converged Newton solve a PostNewton function evaluates ``s' = update_state(end, s_n)``; if
    ``s'`` changes some point's contact force at the step end by more than :data:`EVENT_FORCE_TOL`
    per foot corner (the airborne anchor that follows the point does not count), it applies ``s'``
    and returns a discontinuous error, so Exudyn solves the step again with it. Guards against
    chattering: at most :data:`EVENT_MAX_SOLVES` solves per step, and a candidate that flips back to
    a state already tried in the step ends the iteration; the step is then accepted with the state
    of its last solve (counted in ``Simulation.n_event_guarded``). The post-step function sets
    ``s_{n+1} = update_state(end, s_n)`` (keeping the stick anchor of a state applied in a
    re-solve). An accepted step's end is thus a fixed point of ``update_state`` from ``s_n`` (up to
    the force tolerance) except at guarded steps. Rigid chain: within 1 % of the converged speed up
    to dt = 5e-3 on Table 4.1 (+0.55 % at 3e-3, ~200 re-solves and 3 guarded steps per 10 s), up
    to 2.5e-3 on three designs; ANCF 16: up to 2e-3 (bench/bench_ancf.py).

A solver failure or a non-finite state ends the run as a failed :class:`Result` carrying the reason;
it never escapes as an exception. An interruption does: Ctrl-C (or a SIGTERM that a study turned
into an exception) during the solve stops the solver at the end of the current step and is raised
again after it returned (:func:`_deferred_signals`), instead of surfacing inside an Exudyn user
function as a "solver error".
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import exudyn as exu
import numpy as np

from . import contact as cl
from .params import HopperParams, ParameterError, validate
from .robots.protocol import HopperModel
from .robots.registry import build_robot

#: [N] change of a contact point's force per foot corner, |ΔF_x| + |ΔF_z| at the step end, that
#: makes ``contact_update=event`` re-solve the step (per corner: contact.points 2 and 4 decide
#: alike; also the discontinuous-iteration tolerance)
EVENT_FORCE_TOL = 1e-6
#: Newton solves per step at most with ``contact_update=event`` (the first one included)
EVENT_MAX_SOLVES = 3
#: [B] largest trajectory a run may record (t, q, qt and the contact data of every sample in
#: memory; the files of ``task=simulate`` are about as large). 200 MB is ~220 s of the default
#: rigid chain at 1 ms (906 B per sample), 22x the report's 10 s run; beyond it
#: :func:`run_size_problems` refuses the run and names the ``sim.record_every`` that fits.
MAX_RECORD_BYTES = 200e6
#: [s] wall time after which a run with ``progress=True`` shows a progress bar (on stderr)
PROGRESS_AFTER = 3.0


@dataclass
class Trajectory:
    """Samples of the state at step ends: t (T,), q and qt (T, n), contact data (T, points)."""

    t: np.ndarray
    q: np.ndarray
    qt: np.ndarray
    contact_fx: np.ndarray  # tangential force per contact point [N]
    contact_fz: np.ndarray  # normal force per contact point [N]
    contact_state: np.ndarray  # 0 air, 1 stick, 2 slide


@dataclass
class Result:
    """Outcome of one simulation."""

    params: HopperParams
    ok: bool  # False when the solver failed or the state became non-finite
    reason: str  # empty when ok
    trajectory: Trajectory | None
    robot: HopperModel | None  # a robot of robots.build_robot
    wall_time: float  # [s]
    newton_iterations: int = 0
    steps: int = 0
    metrics: dict[str, Any] = field(default_factory=dict)


def solver_settings(p: HopperParams, n_steps: int, robot: Any = None) -> exu.SimulationSettings:
    """Exudyn settings for a fixed-step implicit run of ``n_steps`` steps of ``sim.dt``.

    With a ``robot`` that has an ``adjust_settings(ss)`` hook, the hook then adapts them to its
    formulation (e.g. the body chain's sparse solver and reused constant mass matrix).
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
    if p.contact_update_mode == "event":
        dc = ti.discontinuous
        dc.iterationTolerance = EVENT_FORCE_TOL
        dc.maxIterations = EVENT_MAX_SOLVES + 1  # Simulation._post_newton ends it earlier
        dc.ignoreMaxIterations = True
        dc.useRecommendedStepSize = True
    adjust = getattr(robot, "adjust_settings", None)
    if adjust is not None:
        adjust(ss)
    return ss


def record_bytes_per_sample(n_coords: int, n_points: int) -> int:
    """[B] one recorded sample: t, q and qt (float64), contact fx, fz (float64), state (int8)."""
    return 8 * (1 + 2 * n_coords + 2 * n_points) + n_points


def run_size_problems(p: HopperParams, n_coords: int, n_points: int) -> list[str]:
    """The recorded trajectory of a run with ``n_coords`` coordinates and ``n_points`` contact
    points, estimated before it starts: [] or one sentence when above :data:`MAX_RECORD_BYTES`.

    Steps = t_end/dt, samples = steps/record_every + 1 (t = 0), bytes per sample from
    :func:`record_bytes_per_sample`.
    """
    s = p.sim
    steps = max(1, int(round(s.t_end / s.dt)))
    per = record_bytes_per_sample(n_coords, n_points)
    samples = steps // s.record_every + 1
    size = samples * per
    if size <= MAX_RECORD_BYTES:
        return []
    every = math.ceil(steps / (MAX_RECORD_BYTES / per - 1))
    return [f"the run would record {_bytes(size)} of trajectory ({samples} samples of"
            f" {per} B: sim.t_end / (sim.dt * sim.record_every) = {s.t_end:g} s /"
            f" ({s.dt:g} s * {s.record_every})), more than {MAX_RECORD_BYTES / 1e6:.0f} MB;"
            f" set sim.record_every={every} (or larger), or a shorter sim.t_end or larger"
            " sim.dt"]


def _bytes(n: float) -> str:
    return f"{n / 1e9:.3g} GB" if n >= 1e9 else f"{n / 1e6:.3g} MB"


def check_run_size(p: HopperParams) -> None:
    """Raise :class:`ParameterError` when a run of ``p`` would record more than
    :data:`MAX_RECORD_BYTES` (builds the robot to count its coordinates, ~20 ms)."""
    robot = build_robot(p)
    found = run_size_problems(p, robot.n, len(robot.points))
    if found:
        raise ParameterError("; ".join(found))


class Simulation:
    """A built robot with its recorder; :meth:`run` integrates from t = 0 to ``sim.t_end``.

    ``record=False`` keeps only the checks and the contact state machine in the post-step
    function (constant memory, e.g. for long FMU runs); the physics is the same. A recording run
    whose trajectory would exceed :data:`MAX_RECORD_BYTES` is refused (:class:`ParameterError`).
    ``physical=False`` skips the checks of :func:`cbh_exu.params.physical_problems` (free flight
    without ground on purpose). ``progress=True`` shows a progress bar on stderr once the run
    has taken :data:`PROGRESS_AFTER` seconds (single runs of the CLI; never in sweep workers).

    With ``sim.contact_update = "event"`` it also sets a pre-step and a PostNewton user function
    (see the module doc); ``n_event_resolves`` counts the re-solves requested for a contact
    switch, ``n_event_guarded`` the steps accepted by the chattering guard.
    """

    def __init__(self, p: HopperParams, *, record: bool = True, physical: bool = True,
                 progress: bool = False, robot: Any = None):
        """``robot``: a robot of ``p`` built by the caller (e.g. around a custom beam); default
        :func:`cbh_exu.robots.build_robot`."""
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
        every = p.sim.record_every
        self._cap = self.n_steps // every + 2 if record else 2  # record=False: t = 0 only
        n, npts = self.robot.n, len(self.robot.points)
        self._t = np.zeros(self._cap)
        self._q = np.zeros((self._cap, n))
        self._qt = np.zeros((self._cap, n))
        self._fx = np.zeros((self._cap, npts))
        self._fz = np.zeros((self._cap, npts))
        self._state = np.zeros((self._cap, npts), dtype=np.int8)
        self._k = 0
        self._step = 0
        self.failure = ""
        self._signals: list[int] = []  # signals noted during the solve (_deferred_signals)
        self.event = p.contact_update_mode == "event"
        self.n_event_resolves = 0
        self.n_event_guarded = 0
        mbs = self.robot.mbs
        mbs.SetPostStepUserFunction(self._post_step)
        if self.event:
            mbs.SetPreStepUserFunction(self._pre_step)
            mbs.SetPostNewtonUserFunction(self._post_newton)
        self.robot.mbs.Assemble()
        q0 = np.array(self.robot.mbs.systemData.GetODE2Coordinates())
        self.robot.reset_contact_states(q0)
        self._accepted = [pt.state for pt in self.robot.points]  # s_n of the current step
        self._tried: list[list[tuple]] | None = None  # force-law keys tried per point (lazy)
        self._changed: set[int] = set()
        self._solves = 0
        self._dirty = False  # a solve of this step ran with states other than s_n
        self._end: tuple | None = None  # last accepted solve: (foot q/qt, kinematics, s')
        self._record(0.0, q0, np.array(self.robot.mbs.systemData.GetODE2Coordinates_t()))
        self._t_last = 0.0

    def _grow(self) -> None:
        self._cap *= 2
        for name in ("_t", "_q", "_qt", "_fx", "_fz", "_state"):
            old = getattr(self, name)
            new = np.zeros((self._cap,) + old.shape[1:], dtype=old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def _record(self, t: float, q: np.ndarray, qt: np.ndarray) -> None:
        forces = [(fx, fz, pt.state.code) for (fx, fz), pt in
                  zip(self.robot.contact_forces(q, qt), self.robot.points, strict=True)]
        self._store(t, q, qt, forces)

    def _store(self, t: float, q: np.ndarray, qt: np.ndarray,
               forces: list[tuple[float, float, int]]) -> None:
        k = self._k
        if k >= self._cap:
            self._grow()
        self._t[k] = t
        self._q[k] = q
        self._qt[k] = qt
        for j, (fx, fz, code) in enumerate(forces):
            self._fx[k, j] = fx
            self._fz[k, j] = fz
            self._state[k, j] = code
        self._k = k + 1

    # -- contact_update = "event" -----------------------------------------------------------
    def _set_states(self, states) -> None:
        for pt, st in zip(self.robot.points, states, strict=True):
            pt.state = st
        sym = getattr(self.robot, "symbolic_contact", None)
        if sym is not None:
            sym.set_states(self.robot.points)

    def _pre_step(self, mbs: exu.MainSystem, t: float) -> bool:
        """Every attempt of a step (also after a step reduction) starts from s_n."""
        if self._dirty:
            self._set_states(self._accepted)
            self._dirty = False
        self._tried = None
        self._changed = set()
        self._solves = 0
        self._end = None
        return True

    def _post_newton(self, mbs: exu.MainSystem, t: float) -> list[float]:
        """[discontinuous error, recommended step]: > 0 re-solves the step with the new state.

        A solve it accepts is remembered (foot coordinates, point kinematics and
        ``update_state(end, s_n)``) so that the post-step function of that step reuses them.
        """
        self._solves += 1
        sd = mbs.systemData
        q, qt = sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t()
        pc = self.p.contact
        acc = self._accepted
        kin = self.robot.points_kinematics(q, qt)
        news = []
        jump_total = 0.0
        proposals = []
        for j, (pt, x, z, vx, vz) in enumerate(kin):
            new = cl.update_state(x, z, vx, vz, acc[j], pc)
            news.append(new)
            if _key(new) == _key(pt.state):
                continue
            f_old = cl.force(x, z, vx, vz, pt.state, pc)
            f_new = cl.force(x, z, vx, vz, new, pc)
            jump = abs(f_new[0] - f_old[0]) + abs(f_new[1] - f_old[1])  # per corner
            if jump > EVENT_FORCE_TOL:
                proposals.append((j, new))
                jump_total += jump
        if proposals:
            if self._tried is None:
                self._tried = [[_key(st)] for st in acc]
            tried = self._tried
            if self._solves >= EVENT_MAX_SOLVES or any(
                    _key(new) in tried[j] for j, new in proposals):
                self.n_event_guarded += 1  # accepted; the post-step sets update_state(end, s_n)
            else:
                states = [pt.state for pt in self.robot.points]
                for j, new in proposals:
                    states[j] = new
                    tried[j].append(_key(new))
                    self._changed.add(j)
                self._set_states(states)
                self._dirty = True
                self._end = None
                self.n_event_resolves += 1
                return [max(jump_total, 2.0 * EVENT_FORCE_TOL), -1.0]
        self._end = (_foot(q, qt), kin, news)
        return [0.0, -1.0]

    def _step_contact_event(self, q, qt) -> list[tuple[float, float, int]]:
        """Accepted step: s_{n+1} = update_state(end, s_n), keeping a re-solve's stick anchor."""
        pc = self.p.contact
        end = self._end
        if end is not None and end[0] == _foot(q, qt):  # the solve _post_newton accepted
            _, kin, news = end
        else:
            kin = self.robot.points_kinematics(q, qt)
            news = [cl.update_state(x, z, vx, vz, s_n, pc)
                    for (_, x, z, vx, vz), s_n in zip(kin, self._accepted, strict=True)]
        out = []
        states = []
        for j, ((pt, x, z, vx, vz), new) in enumerate(zip(kin, news, strict=True)):
            if j in self._changed and _key(new) == _key(pt.state):
                new = pt.state  # keep the anchor the re-solved step used
            states.append(new)
            fx, fz = cl.force(x, z, vx, vz, new, pc)
            out.append((pt.corners * fx, pt.corners * fz, new.code))
        self._set_states(states)
        self._dirty = False
        self._accepted = states
        self._changed = set()
        self._end = None
        return out

    # ------------------------------------------------------------------------------------------
    def _step_contact(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float, int]]:
        if self.event:
            return self._step_contact_event(q, qt)
        step = getattr(self.robot, "step_contact", None)
        if step is not None:
            return step(q, qt)
        self.robot.update_contact_states(q, qt)
        return [(fx, fz, pt.state.code) for (fx, fz), pt in
                zip(self.robot.contact_forces(q, qt), self.robot.points, strict=True)]

    def _post_step(self, mbs: exu.MainSystem, t: float) -> bool:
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
        self._step += 1
        forces = self._step_contact(q, qt)
        if not math.isfinite(sum(fx + fz for fx, fz, _ in forces)):
            self.failure = f"non-finite contact force at t = {t:.6g} s"
            return False
        if self.record and self._step % self.p.sim.record_every == 0:
            self._store(t, q, qt, forces)
        if self.progress and self._step % self._tick_every == 0:
            self._tick(t)
        return True

    def _tick(self, t: float) -> None:
        """Progress bar of the simulated time, shown once the run takes > PROGRESS_AFTER s."""
        if self._bar is None:
            if time.perf_counter() - self._wall0 < PROGRESS_AFTER:
                return
            import sys

            from tqdm import tqdm

            self._bar = tqdm(total=float(self.p.sim.t_end), initial=float(t), desc="simulate",
                             unit="s", file=sys.stderr, mininterval=1.0, dynamic_ncols=True,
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
        k = self._k
        return Trajectory(self._t[:k].copy(), self._q[:k].copy(), self._qt[:k].copy(),
                          self._fx[:k].copy(), self._fz[:k].copy(), self._state[:k].copy())

    def run(self) -> Result:
        """Integrate to ``sim.t_end``; failures become a failed :class:`Result`."""
        p = self.p
        settings = solver_settings(p, self.n_steps, self.robot)
        solver = exu.MainSolverImplicitSecondOrder()
        t0 = self._wall0 = time.perf_counter()
        reason = ""
        try:
            with _deferred_signals(self._signals):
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
        if ok and self._step < self.n_steps:
            ok, reason = False, f"stopped after {self._step} of {self.n_steps} steps"
        newton = int(getattr(solver.it, "newtonStepsCount", 0))
        return Result(p, ok, reason, self.trajectory(), self.robot, wall, newton, self._step)


@contextmanager
def _deferred_signals(noted: list[int]) -> Iterator[None]:
    """Within the block SIGINT/SIGTERM with a Python handler are only noted in ``noted``.

    A Python signal handler runs inside whatever Python code is executing, here an Exudyn user
    function: its exception (KeyboardInterrupt) would become a solver error, and Ctrl-C a failed
    run. Noted signals stop the solver at the next post-step call; at the end of the block the
    original handlers are back and called for each noted signal (raising KeyboardInterrupt, ...).
    Only in the main thread (the only one that receives signals); ignored signals stay ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if callable(handler):
            saved[signum] = handler
            signal.signal(signum, lambda s, _frame: noted.append(s))
    try:
        yield
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(noted):
            handler = saved.get(signum)
            if callable(handler):
                handler(signum, None)


def _foot(q, qt) -> tuple[float, ...]:
    """The foot's coordinates and rates (x, z, pitch): what the contact kinematics depend on."""
    return (q[0], q[1], q[2], qt[0], qt[1], qt[2])


def _key(s: cl.ContactState) -> tuple:
    """The part of a contact state that decides the force law (not the airborne anchor)."""
    return (s.stance, s.sliding, s.slide_dir)


def simulate(p: HopperParams, *, with_metrics: bool = True, physical: bool = True,
             progress: bool = False) -> Result:
    """Build and run one simulation; compute its metrics (see :mod:`cbh_exu.metrics`).

    ``physical`` and ``progress`` as for :class:`Simulation`. Invalid parameters (also an absurd
    run size) and a design that cannot be built give a failed result with the reason.
    """
    t0 = time.perf_counter()
    try:
        sim = Simulation(p, physical=physical, progress=progress)
    except Exception as exc:  # noqa: BLE001 -- a design that cannot be built is a failed point
        res = Result(p, False, f"build error: {exc}", None, None, time.perf_counter() - t0)
    else:
        res = sim.run()
    if with_metrics:
        from .metrics import compute_metrics

        try:
            res.metrics = compute_metrics(res)
        except Exception as exc:  # noqa: BLE001 -- a metrics failure is a failed point too
            res.ok, res.reason = False, f"metrics error: {exc}"
            res.metrics = compute_metrics(Result(p, False, res.reason, None, None,
                                                 res.wall_time))
    return res


def real_time_factor(res: Result) -> float:
    """Simulated seconds per wall-clock second."""
    return res.params.sim.t_end / res.wall_time if res.wall_time > 0 else math.inf
