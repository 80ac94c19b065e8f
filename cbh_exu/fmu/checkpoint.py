"""Exact FMU states in bounded memory: a stepped run (:class:`~cbh_exu.simulation.stepper.Stepper`)
cut into checkpoints.

The stepper's own state (:meth:`cbh_exu.simulation.stepper.Stepper.get_state`) is the journal of
every step and command since t = 0, and restoring it replays the whole run: its size and the time
of one fmi2SetFMUstate grew with the simulated time (bench/RESULTS.md, section "FMU reliability and
FMI 3.0"). A :class:`CheckpointedRun` bounds both. Every :data:`CHECKPOINT_STEPS` accepted solver
steps (at the first communication point after them) it takes a :class:`Snapshot` of the whole
integrator state and **restarts the run from it** (:func:`resume`): a new stepper whose solver
starts from the snapshot. A saved FMU state is then the last snapshot plus the journal since it (at
most
:data:`CHECKPOINT_STEPS` solver steps and :data:`CHECKPOINT_ENTRIES` journal entries), and
restoring it is :func:`resume` of that snapshot plus a replay of that journal.

Why the live run restarts too
-----------------------------
Exudyn's solver state cannot be read and written completely from Python: the modified-Newton
Jacobian lives inside the solver, and ``SolveSteps`` restarts every step-size recovery. A restored
run that only copied the state would part from the original within the Newton tolerance, which
the hopping dynamics amplifies (the stepper's module doc). Because the original run
restarts from the same snapshot in the same way, the two are the same computation: a restored
state continues **bit for bit** like the original (tests/system/test_fmu_reliability.py). The
price: at each checkpoint the live run itself departs from an uninterrupted
:func:`cbh_exu.simulation.simulate` run by a fresh Jacobian (within the Newton tolerance), as a
change of ``omega_command`` does; up to the first checkpoint (5 s at the default ``sim.dt``) the
FMU's run is ``simulate``'s to round-off.

What a snapshot holds
---------------------
q, q̇, q̈ and generalized-α's algorithmic accelerations ``a`` (Exudyn initializes ``a`` from the
initial accelerations when ``computeInitialAccelerations`` is off: :func:`resume` starts the solver
with q̈ := a and then sets the current q̈), the Lagrange multipliers, the solver's time (Exudyn's
accumulated sum, so the step grid continues exactly), the contact points' discrete states (stance,
slide, anchor), the rotor command and the stepper's failure.

This module uses only the public hooks of :class:`~cbh_exu.simulation.stepper.Stepper`,
:class:`~cbh_exu.simulation.Simulation` (``restart_at``: the solver's start call at the checkpoint
is not a step) and the contact-update policies (``restart``: the next step's start states).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np

from ..contact import ContactState
from ..params import HopperParams
from ..simulation.stepper import Stepper

log = logging.getLogger(__name__)

#: accepted solver steps between checkpoints (5 s at sim.dt = 1 ms): what one fmi2SetFMUstate
#: replays at most. A checkpoint rebuilds the robot, so a shorter interval slows every run down
#: (both costs: bench/RESULTS.md, section "FMU reliability and FMI 3.0")
CHECKPOINT_STEPS = 5000
#: journal entries (communication steps and command changes) between checkpoints at most (a
#: safety bound: every communication step is at least one solver step)
CHECKPOINT_ENTRIES = 10000


@dataclass(frozen=True)
class Snapshot:
    """The complete state of a stepped run at one communication point (see the module doc)."""

    time: float  # [s] the solver's time (its accumulated sum of steps)
    q: bytes  # float64 arrays as bytes: exact and hashable
    qt: bytes
    qtt: bytes
    a_alg: bytes  # generalized-alpha's algorithmic accelerations
    ae: bytes  # Lagrange multipliers
    contact: tuple[ContactState, ...]
    omega: float  # [rad/s] the rotor command in force
    steps: int  # accepted solver steps since t = 0

    def nbytes(self) -> int:
        """Size of the arrays [B] (what a saved state costs besides its journal)."""
        return len(self.q) + len(self.qt) + len(self.qtt) + len(self.a_alg) + len(self.ae)


def _arr(data: bytes) -> np.ndarray:
    return np.frombuffer(data, dtype=np.float64).copy()


def take_snapshot(st: Stepper, steps_before: int = 0) -> Snapshot:
    """The state of ``st`` (paused at a communication point, not failed)."""
    sd = st.robot.mbs.systemData
    return Snapshot(
        time=float(st.solver.it.currentTime),
        q=np.asarray(sd.GetODE2Coordinates(), dtype=np.float64).tobytes(),
        qt=np.asarray(sd.GetODE2Coordinates_t(), dtype=np.float64).tobytes(),
        qtt=np.asarray(sd.GetODE2Coordinates_tt(), dtype=np.float64).tobytes(),
        a_alg=np.asarray(st.solver.GetAAlgorithmic(), dtype=np.float64).tobytes(),
        ae=np.asarray(sd.GetAECoordinates(), dtype=np.float64).tobytes(),
        contact=tuple(pt.state for pt in st.robot.points),
        omega=float(st.omega_command),
        steps=steps_before + int(st.steps))


def resume(p: HopperParams, snap: Snapshot | None, *, record: bool = False) -> Stepper:
    """A new, initialized :class:`Stepper` of ``p`` at ``snap`` (at t = 0 when None)."""
    st = Stepper(p, record=record).initialize()
    if snap is None:
        return st
    mbs, solver, ss = st.robot.mbs, st.solver, st.settings
    dt = float(solver.it.maxStepSize)
    sd = mbs.systemData
    initial, current = exu.ConfigurationType.Initial, exu.ConfigurationType.Current
    sd.SetODE2Coordinates(_arr(snap.q), configuration=initial)
    sd.SetODE2Coordinates_t(_arr(snap.qt), configuration=initial)
    sd.SetODE2Coordinates_tt(_arr(snap.a_alg), configuration=initial)  # -> a (module doc)
    ti = ss.timeIntegration
    n = max(1, int(ti.numberOfSteps))
    ti.startTime = snap.time
    ti.endTime = snap.time + n * dt
    ti.generalizedAlpha.computeInitialAccelerations = False
    ti.generalizedAlpha.resetAccelerations = False
    solver.FinalizeSolver(mbs, ss)
    if not solver.InitializeSolver(mbs, ss):
        st.close()
        raise RuntimeError("Exudyn could not initialize the solver at the checkpoint")
    solver.it.maxStepSize = dt  # exactly sim.dt, not (end - start) / n
    solver.it.currentStepSize = dt
    sd.SetODE2Coordinates_tt(_arr(snap.qtt), configuration=current)
    if len(snap.ae):
        sd.SetAECoordinates(_arr(snap.ae), configuration=current)
    st.sim.update.restart(list(snap.contact))  # the next step's start states
    st.sim.restart_at(snap.time)  # SolveSteps' call at its start is not a step
    if snap.omega != float(p.design.omega):  # a master's command (ramped while a spin-up lasts)
        st.sim.set_omega_command(snap.omega)
    st.omega_command = snap.omega
    st.time = snap.time
    return st


class CheckpointedRun:
    """A stepped run of ``p`` whose states are bounded and exact (module doc).

    The methods are the stepper's (:meth:`do_step`, :meth:`set_omega_command`, :meth:`outputs`,
    :meth:`step_problem`, :meth:`close`); :attr:`stepper` is the live stepper (it changes at every
    checkpoint).
    """

    def __init__(self, p: HopperParams, *, record: bool = False,
                 every: int = CHECKPOINT_STEPS, entries: int = CHECKPOINT_ENTRIES):
        self.p = p
        self.record = record
        self.every = int(every)
        self.entries = int(entries)
        self.base: Snapshot | None = None  # the checkpoint the live stepper started from
        self.stepper: Stepper = resume(p, None, record=record)
        self.n_checkpoints = 0
        self._n_entries = 0

    # -- the stepper's interface --------------------------------------------------------------
    @property
    def time(self) -> float:
        """[s] model time of the last communication point."""
        return self.stepper.time

    @property
    def failure(self) -> str:
        return self.stepper.failure

    @property
    def steps(self) -> int:
        """Accepted solver steps since t = 0."""
        return (self.base.steps if self.base else 0) + int(self.stepper.steps)

    @property
    def dt(self) -> float:
        """[s] the solver's nominal step (sim.dt as Exudyn has it)."""
        return float(self.p.sim.dt)

    def step_problem(self, t: float, h: float) -> str:
        return self.stepper.step_problem(t, h)

    def outputs(self) -> dict[str, float]:
        return self.stepper.outputs()

    def set_omega_command(self, w: float) -> None:
        before = self.stepper.omega_command
        self.stepper.set_omega_command(w)
        if self.stepper.omega_command != before:
            self._n_entries += 1

    def do_step(self, t: float, h: float) -> bool:
        """:meth:`Stepper.do_step`; at the first communication point after :attr:`every` solver
        steps (or :attr:`entries` journal entries) since the last checkpoint, a new one."""
        ok = self.stepper.do_step(t, h)
        if h > 0:
            self._n_entries += 1
        if ok and (self.stepper.steps >= self.every or self._n_entries >= self.entries):
            self.checkpoint()
        return ok

    def checkpoint(self) -> None:
        """Restart the live run from a snapshot of its state (it becomes :attr:`base`)."""
        old = self.stepper
        snap = take_snapshot(old, self.base.steps if self.base else 0)
        old.close()
        self.stepper = resume(self.p, snap, record=self.record)
        self.base = snap
        self._n_entries = 0
        self.n_checkpoints += 1
        log.debug("checkpoint at t = %.9g s after %d steps", snap.time, snap.steps)

    def close(self) -> None:
        self.stepper.close()

    # -- states -------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """The last checkpoint and the journal since it (bounded; see the module doc)."""
        st = self.stepper.get_state()
        return {"base": self.base, "journal": st["journal"], "time": st["time"],
                "failure": st["failure"], "q": st["q"], "qt": st["qt"],
                "n_entries": self._n_entries}

    def set_state(self, state: dict[str, Any]) -> None:
        """Back to a state of :meth:`get_state`: resume its checkpoint, replay its journal,
        check that q and q̇ are the saved ones bit for bit."""
        self.stepper.close()
        self.base = state["base"]
        st = self.stepper = resume(self.p, self.base, record=self.record)
        for entry in state["journal"]:
            if entry[0] == "omega":
                st.set_omega_command(entry[1])
            elif not st.do_step(entry[1], entry[2]):
                break
        st.failure = state.get("failure", st.failure)
        self._n_entries = int(state.get("n_entries", 0))
        q, qt = st.state_vectors()
        if not (np.array_equal(q, np.asarray(state["q"]))
                and np.array_equal(qt, np.asarray(state["qt"]))):
            raise RuntimeError("replaying the journal from the checkpoint did not reproduce the"
                               " saved state")

    def journal_length(self) -> int:
        """Entries in the live stepper's journal (what a saved state holds besides the
        checkpoint)."""
        return len(self.stepper.get_state()["journal"])
